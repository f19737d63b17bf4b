from setuptools import find_packages, setup

package_name = 'hil_common'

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
    maintainer='hil-fault-lab developers',
    maintainer_email='dev@hil-fault-lab.invalid',
    description=(
        'ROS plumbing every hil-fault-lab node uses (loopback discovery, node main, QoS, stamps), '
        'the typed YAML reader and the base error type.'
    ),
    license='Apache-2.0',
)
