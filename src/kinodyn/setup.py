# SPDX-License-Identifier: Apache-2.0
from glob import glob

from setuptools import Extension, find_packages, setup

package_name = 'kinodyn'

setup(
    name=package_name,
    version='0.2.0',
    packages=find_packages(exclude=['test']),
    # urdf_ik's per-pose work (BENCHMARKS.md: why it is compiled); plain C, no dependency
    ext_modules=[Extension('kinodyn.core._chain', ['kinodyn/core/_chain.c'],
                           extra_compile_args=['-O3', '-std=c99', '-fno-math-errno'])],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # config/ is the workspace's config/ (a symlink), installed so `ros2 run` users find it.
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        # The robot descriptions: `kinodyn urdf rrp|ppr` for config/ (a test keeps them equal).
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
    ],
    install_requires=['setuptools'],
    extras_require={'test': ['pytest']},
    tests_require=['pytest'],
    zip_safe=False,
    maintainer='kinodyn developers',
    maintainer_email='dev@kinodyn.example.com',
    description=('Closed-form RRP inverse kinematics, PPR Lagrangian dynamics and URDF inverse '
                 'dynamics (Pinocchio) as ROS 2 nodes.'),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            # the nodes start in entry_points, which installs the stop signals before the imports
            'rrp_ik_node = kinodyn.ros.entry_points:rrp_ik_node',
            'ppr_dynamics_node = kinodyn.ros.entry_points:ppr_dynamics_node',
            'ppr_sim_node = kinodyn.ros.entry_points:ppr_sim_node',
            'urdf_dynamics_node = kinodyn.ros.entry_points:urdf_dynamics_node',
            'urdf_ik_node = kinodyn.ros.entry_points:urdf_ik_node',
            'urdf_sim_node = kinodyn.ros.entry_points:urdf_sim_node',
            'kinodyn = kinodyn.tools.cli:main',
            'kinodyn_demo = kinodyn.tools.demo:main',
        ],
    },
)
