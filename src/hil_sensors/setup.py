from setuptools import find_packages, setup

package_name = 'hil_sensors'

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
    description='Sensor measurement models (IMU, magnetometer, barometer, GNSS simple and constellation) and their nodes.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'imu_node = hil_sensors.nodes.imu_node:main',
            'mag_node = hil_sensors.nodes.mag_node:main',
            'baro_node = hil_sensors.nodes.baro_node:main',
            'gnss_node = hil_sensors.nodes.gnss_node:main',
        ],
    },
)
