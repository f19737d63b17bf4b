from setuptools import find_packages, setup

package_name = 'hil_autopilot'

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
        'Reference autopilot (device under test): error-state EKF per IMU with selector, cascaded '
        'multirotor control with a control-allocation mixer, mission executor and failsafes.'
    ),
    license='Apache-2.0',
    entry_points={'console_scripts': [
        'autopilot_node = hil_autopilot.nodes.autopilot_node:main',
    ]},
)
