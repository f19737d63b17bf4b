from setuptools import find_packages, setup

package_name = 'hil_drivers'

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
        'PX4-style sensor drivers over SPI/I2C/UART transactions, shared by the MAVLink replay '
        'and the reference autopilot board support.'
    ),
    license='Apache-2.0',
)
