from setuptools import find_packages, setup

package_name = 'hil_faults'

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
    description='Fault data model, every fault effect, the fault-list schema and the fault_injector node.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fault_injector = hil_faults.nodes.fault_injector:main',
        ],
    },
)
