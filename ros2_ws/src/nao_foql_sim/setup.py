from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'nao_foql_sim'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*')),
        ('share/' + PACKAGE + '/scenarios', glob('scenarios/*')),
        ('share/' + PACKAGE + '/urdf', glob('urdf/*')),
        ('share/' + PACKAGE + '/robot', glob('robot/*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='nao-foql developers',
    maintainer_email='nao-foql@example.org',
    description='pybullet NAO simulator node (URDF from primitives, head laser, walking with drift, /clock) and the real-NAO bridge, with the same topics.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'nao_sim = nao_foql_sim.sim_node:main',
            'nao_bridge = nao_foql_sim.nao_bridge_node:main',
        ],
    },
)
