from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_safety'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='nao-foql developers',
    maintainer_email='nao-foql@example.org',
    description='Safety stop between the velocity source and the robot: zero velocity when returns enter the stop zone.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'safety_stop = nao_safety.safety_stop_node:main',
        ],
    },
)
