from setuptools import find_packages, setup

PACKAGE = "pkg_common"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["fastdds_profile.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Node plumbing of the lab: runner, parameters, names, JointState wire format",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "param_client = pkg_common.param_client:main",
        ],
    },
)
