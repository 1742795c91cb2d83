from glob import glob

from setuptools import find_packages, setup

PACKAGE = "pkg_viz"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/config", glob("config/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="The live view: the graph in Foxglove (WebSocket), with a 3D scene",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "live_view_node = pkg_viz.live_view_node:main",
        ],
    },
)
