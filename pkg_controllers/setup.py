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
        # the built-in laws, registered as any other package registers one (README)
        "pkg_controllers.laws": [
            "slotine_li = pkg_controllers.slotine_li:AdaptiveSlotineLi",
            "slotine_li_fixed = pkg_controllers.slotine_li:FixedSlotineLi",
            "fpt_svd = pkg_controllers.fpt_svd:FptSvdLaw",
            "rfpt = pkg_controllers.rfpt:Rfpt",
            "slotine_li_sigma = pkg_controllers.robust_slotine_li:SigmaModification",
            "slotine_li_emod = pkg_controllers.robust_slotine_li:EModification",
            "slotine_li_deadzone = pkg_controllers.robust_slotine_li:DeadZone",
            "slotine_li_projection = pkg_controllers.robust_slotine_li:Projection",
        ],
    },
)
