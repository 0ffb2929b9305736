from setuptools import find_packages, setup

package_name = 'dpso_common'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='DPSO maintainers',
    maintainer_email='dpso-maintainers@example.com',
    description='What every package of the swarm shares: Khepera III constants, random streams, '
                'differential drive, crash-safe files, rejection counts, node main, QoS, diagnostics.',
    license='Apache-2.0',
)
