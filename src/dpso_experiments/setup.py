from glob import glob

from setuptools import find_packages, setup

package_name = 'dpso_experiments'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DPSO maintainers',
    maintainer_email='dpso-maintainers@example.com',
    description='Launch, orchestration, headless experiment runner and plots for the distributed PSO swarm.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'run = dpso_experiments.run:main',
            'experiment = dpso_experiments.experiment:main',
            'recorder = dpso_experiments.recorder:main',
            'results = dpso_experiments.results_node:main',
            'replay = dpso_experiments.replay:main',
        ],
    },
)
