from setuptools import find_packages, setup

package_name = 'hil_adapter_bridge'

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
    description='Chip emulators (ICM-20689, IST8310, MS5611, u-blox M8N), bit-level buses, FPGA UDP link, software FPGA and MAVLink HIL bridge.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bridge_node = hil_adapter_bridge.nodes.bridge_node:main',
            'soft_fpga = hil_adapter_bridge.soft_fpga:main',
        ],
    },
)
