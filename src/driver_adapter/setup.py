from setuptools import find_packages, setup

package_name = 'driver_adapter'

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
    description='Adapter from a standard robot driver (Range per IR sensor, Twist, JointState) '
                'to the robot node\'s topics (IrProximity, TwistStamped, joint_states).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'driver_adapter = driver_adapter.adapter_node:main',
        ],
    },
)
