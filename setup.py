"""ament_python build of cable_buoy_ros (colcon) that is also a plain pip-installable package.

Its run-time dependencies are declared where each installer looks: ``package.xml`` for
rosdep on a ROS machine, ``requirements.txt`` (pinned) for pip; ``install_requires`` names
only setuptools, as ament_python packages do.

Console scripts go to ``<prefix>/lib/cable_buoy_ros`` for colcon (see setup.cfg, that is
where ``ros2 run`` looks); a pip install (wheel or editable) puts them in the
environment's ``bin``.  ``config/*.yaml``, ``data/*`` and the ament index marker are
installed as data files under ``<prefix>/share`` (``data/`` recursively, so
rosbag2 bag directories work); ``cable_buoy_ros.resources.share_path``
finds them there, or in the source checkout.

rosbags has no rosdep key: on a ROS machine install it with pip (see README).
"""

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'cable_buoy_ros'


def _files(pattern):
    return sorted(path for path in glob(pattern) if os.path.isfile(path))


def _tree(top, destination):
    """data_files entries for every file below ``top`` (e.g. rosbag2 bag directories)."""
    entries = []
    for directory, subdirs, files in os.walk(top):
        subdirs.sort()
        files = sorted(os.path.join(directory, name) for name in files)
        if files:
            relative = os.path.relpath(directory, top)
            target = destination if relative == os.curdir else \
                destination + '/' + relative.replace(os.sep, '/')
            entries.append((target, files))
    return sorted(entries)


setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', _files('config/*.yaml')),
    ] + _tree('data', 'share/' + package_name + '/data'),
    install_requires=['setuptools'],
    # cable-buoy replay-archive (Dask cluster, Parquet tables); imported only when used
    extras_require={'archive': ['dask[distributed]', 'pyarrow']},
    python_requires='>=3.10',
    zip_safe=True,
    maintainer='cable_buoy_ros maintainers',
    maintainer_email='maintainers@users.noreply.cablebuoyros.example',
    description='Mooring monitoring: taut cable-buoy equilibrium, natural frequencies and '
                'VIV screening as a ROS 2 node',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'mooring_monitor = cable_buoy_ros.tools.entry_points:mooring_monitor',
            'bag_player = cable_buoy_ros.tools.entry_points:bag_player',
            'cable-buoy = cable_buoy_ros.tools.entry_points:cable_buoy',
        ],
    },
)
