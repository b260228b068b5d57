"""ament_python set-up of ccc_planner (plain setuptools: no third-party imports here)."""

from glob import glob

from setuptools import Extension, find_packages, setup

package_name = "ccc_planner"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench", "bench.*", "scripts", "ccc_planner_msgs"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    # the native twins of the search's two innermost loops (ccc_planner/native): plain C on the Python C API,
    # no -ffp-contract so that results stay bit-identical to the numpy twins
    ext_modules=[Extension("ccc_planner.native.kernels", ["ccc_planner/native/kernels.c"],
                           extra_compile_args=["-O2", "-ffp-contract=off"])],
    install_requires=["setuptools", "numpy", "scipy"],
    extras_require={"dask": ["distributed"]},  # plan_batch(client=...), ccc-plan --scheduler (optional)
    zip_safe=False,  # a compiled extension
    maintainer="ccc_planner maintainers",
    maintainer_email="ccc_planner@example.com",
    description="Curvature-bounded CCC paths of a desired length between two oriented points",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "ccc_planner_node = ccc_planner.ros.executables:planner_node",
            "ccc-plan = ccc_planner.cli:main",
            "ccc-feed = ccc_planner.ros.feed:main",
            "ccc-mission = ccc_planner.ros.mission:main",
            "ccc-bag = ccc_planner.bag.cli:main",
            "ccc_vehicle_sim = ccc_planner.ros.executables:vehicle_sim",
        ],
    },
)
