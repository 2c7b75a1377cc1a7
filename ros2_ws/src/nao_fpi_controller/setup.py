from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_fpi_controller'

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
    description='Fractional-order PI^alpha controller that tracks the planned path on /cmd_vel.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fpi_controller = nao_fpi_controller.fpi_controller_node:main',
        ],
    },
)
