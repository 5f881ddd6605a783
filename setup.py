from glob import glob

from setuptools import find_packages, setup

package_name = "hot_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["hot_core", "hot_core.*", "hot_ros", "hot_ros.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        ("share/" + package_name + "/config/tasks", glob("config/tasks/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="HOT developers",
    maintainer_email="hot@example.com",
    description="HOT: robot tool design from scratch, as a ROS 2 package",
    license="MIT",
    entry_points={
        "console_scripts": [
            "hot = hot_core.cli:main",
            "designer = hot_ros.designer:main",
            "executor = hot_ros.executor:main",
            "mujoco_arm = hot_ros.mujoco_arm:main",
        ],
    },
)
