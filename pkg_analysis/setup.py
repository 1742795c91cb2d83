from setuptools import find_packages, setup

PACKAGE = "pkg_analysis"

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
    description="Offline analysis of recorded runs: metrics, figures, report, claims",
    license="Apache-2.0",
)
