from setuptools import find_packages, setup

PACKAGE = "pkg_controllers"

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
    description="Slotine-Li and FPT/SVD adaptive controllers and controller_node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "controller_node = pkg_controllers.controller_node:main",
        ],
    },
)
