from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_live_view'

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
    description='Live view: every topic of the graph relayed over the Foxglove WebSocket protocol, with the frames.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'live_view = nao_live_view.live_view_node:main',
        ],
    },
)
