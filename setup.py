"""The ament side of the package; all metadata is in pyproject.toml.

colcon (ament_python) runs ``setup.py install``: these data files give ``ros2 run`` /
``ros2 launch`` the package marker, the manifest, the launch files and the parameter files
under ``share/vinenav/``. A pip install puts the same files under its prefix's share/.
"""

from glob import glob

from setuptools import setup

PKG = "vinenav"
dist = setup(
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PKG}"]),
        (f"share/{PKG}", ["package.xml"]),
        (f"share/{PKG}/launch", sorted(glob("src/vinenav/ros/launch/*.launch*"))),
        (f"share/{PKG}/params", sorted(glob("src/vinenav/ros/params/*"))),
    ],
)

# colcon-python-setup-py reads this configured distribution back with ast.literal_eval, and
# setuptools keeps requires-python as a packaging SpecifierSet, whose repr is no literal
# (colcon/colcon-core#584): give colcon the plain text of it.
for holder in (dist, dist.metadata):
    if getattr(holder, "python_requires", None) is not None:
        holder.python_requires = str(holder.python_requires)
