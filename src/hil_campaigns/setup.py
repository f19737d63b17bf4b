from setuptools import find_packages, setup

package_name = 'hil_campaigns'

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
        'Campaign schema, offline and graph runners, recorder, bag I/O, sweeps, reports, launcher '
        'and the hil command line of hil-fault-lab.'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'recorder = hil_campaigns.nodes.recorder:main',
            'hil = hil_campaigns.cli:main',
        ],
    },
)
