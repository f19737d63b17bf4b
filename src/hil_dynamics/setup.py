from setuptools import find_packages, setup

package_name = 'hil_dynamics'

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
        'Vehicle dynamics (6DOF rigid body, actuators, airframes), environment (WGS84 gravity, ISA, '
        'WMM, geodesy) and flight tasks for hil-fault-lab.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'dynamics_node = hil_dynamics.nodes.dynamics_node:main',
        ],
    },
)
