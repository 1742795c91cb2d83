from setuptools import find_packages, setup

PACKAGE = "pkg_plant"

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
    description="Cart + double pendulum with LuGre friction: model, stepper and plant_node",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant_node = pkg_plant.plant_node:main",
        ],
    },
)
