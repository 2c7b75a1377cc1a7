from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_foql_planner'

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
    description='Obstacle monitor and Fuzzy-Optimized Q-Learning (FOQL) checkerboard planner.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'obstacle_monitor = nao_foql_planner.obstacle_monitor_node:main',
            'foql_planner = nao_foql_planner.foql_planner_node:main',
        ],
    },
)
