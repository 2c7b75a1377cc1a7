from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_fastslam'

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
    description='FastSLAM 1.0 localization from the head laser and odometry, with unknown data association.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'fastslam = nao_fastslam.fastslam_node:main',
        ],
    },
)
