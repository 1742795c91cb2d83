from setuptools import find_packages, setup

PACKAGE = "pkg_mcap"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="rosbag2-compatible MCAP recorder, replay, reader and analysis",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder_node = pkg_mcap.recorder_node:main",
            "replay_node = pkg_mcap.replay_node:main",
        ],
    },
)
