from glob import glob

from setuptools import find_packages, setup

package_name = 'relpos_emulator'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DPSO maintainers',
    maintainer_email='dpso-maintainers@example.com',
    description='Emulates the Khepera III relative-positioning board: range and bearing with noise and occlusion.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'relpos_emulator = relpos_emulator.relpos_node:main',
        ],
    },
)
