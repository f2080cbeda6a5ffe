"""Robots by name: the URDFs of the ``example-robot-data`` package (the extra ``robots``).

``model.robot: NAME`` names a robot as example-robot-data's own loaders do (``panda``, ``ur5``,
``kinova``, ``z1``, ``xarm7``, ...). planner reads only the URDF file's path from the installed
package (never a loader's ``RobotWrapper``): the package ships the URDFs and meshes under
``cmeel.prefix/share/example-robot-data/robots``, and its URDFs name their meshes
``package://example-robot-data/robots/...``, which resolve against ``cmeel.prefix/share``.

``package://PKG/PATH`` URIs resolve as Pinocchio's loaders resolve them, ``DIR/PKG/PATH`` for
the first directory where it exists: the case's ``model.package_dirs`` (relative to the case
file), then the robot's package, then the directories of ``ROS_PACKAGE_PATH`` and the ``share``
folders of ``AMENT_PREFIX_PATH``, then the installed example-robot-data.
"""

from __future__ import annotations

import difflib
import importlib.metadata
import os
from dataclasses import dataclass
from pathlib import Path

from planner.errors import InputError

PACKAGE = "example-robot-data"
INSTALL = "pip install 'planner[robots]'"
SHARE = "cmeel.prefix/share"  # inside the installed distribution: the package directory

# name -> the URDF inside the package's robots/ folder: the names of example-robot-data's
# loaders (``example_robot_data.load(name)``) that load a URDF ("ur3" is the UR3's own URDF,
# where the loaders' table points it to the UR5's). Some are not in every version (the Bravo 7
# arms are in 5.0.0, not in 6.0.0): resolving one that is missing says so.
CATALOGUE = {
    "a1": "a1_description/urdf/a1.urdf",
    "alex_nub_hands": "alex_description/urdf/alex_nub_hands.urdf",
    "alex_psyonic_hands": "alex_description/urdf/alex_psyonic_hands.urdf",
    "alex_sake_hands": "alex_description/urdf/alex_sake_hands.urdf",
    "alexander": "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
    "allegro_left_hand": "allegro_hand_description/urdf/allegro_left_hand.urdf",
    "allegro_right_hand": "allegro_hand_description/urdf/allegro_right_hand.urdf",
    "anymal": "anymal_b_simple_description/robots/anymal.urdf",
    "anymal_c": "anymal_c_simple_description/urdf/anymal.urdf",
    "anymal_kinova": "anymal_b_simple_description/robots/anymal-kinova.urdf",
    "asr_twodof": "asr_twodof_description/urdf/TwoDofs.urdf",
    "b1": "b1_description/urdf/b1.urdf",
    "b1_z1": "b1_description/urdf/b1-z1.urdf",
    "baxter": "baxter_description/urdf/baxter.urdf",
    "bluevolta_bravo7_gripper": "bluevolta_description/urdf/bluevolta_bravo7_gripper.urdf",
    "bluevolta_bravo7_no_ee": "bluevolta_description/urdf/bluevolta_bravo7_no_ee.urdf",
    "bolt": "bolt_description/robots/bolt.urdf",
    "borinot": "borinot_description/urdf/borinot_flying_arm_2.urdf",
    "bravo7_gripper": "bravo7_description/urdf/bravo7_gripper.urdf",
    "bravo7_no_ee": "bravo7_description/urdf/bravo7_no_ee.urdf",
    "centauro": "centauro_description/urdf/centauro.urdf",
    "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    "double_pendulum_continuous":
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
    "double_pendulum_simple": "double_pendulum_description/urdf/double_pendulum_simple.urdf",
    "falcon_bravo7_gripper": "falcon_description/urdf/falcon_bravo7_gripper.urdf",
    "falcon_bravo7_no_ee": "falcon_description/urdf/falcon_bravo7_no_ee.urdf",
    "finger_edu": "finger_edu_description/robots/finger_edu.urdf",
    "g1": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
    "g1_with_hands": "g1_description/urdf/g1_29dof_with_hand_rev_1_0.urdf",
    "go1": "go1_description/urdf/go1.urdf",
    "go2": "go2_description/urdf/go2.urdf",
    "hector": "hector_description/robots/quadrotor_base.urdf",
    "hextilt": "hextilt_description/urdf/hextilt_flying_arm_5.urdf",
    "human": "human_description/robots/human.urdf",
    "hyq": "hyq_description/robots/hyq_no_sensors.urdf",
    "icub": "icub_description/robots/icub.urdf",
    "icub_reduced": "icub_description/robots/icub_reduced.urdf",
    "iris": "iris_description/robots/iris_simple.urdf",
    "kinova": "kinova_description/robots/kinova.urdf",
    "laikago": "laikago_description/urdf/laikago.urdf",
    "panda": "panda_description/urdf/panda.urdf",
    "panda_collision": "panda_description/urdf/panda_collision.urdf",
    "pr2": "pr2_description/urdf/pr2.urdf",
    "quadruped": "quadruped_description/urdf/quadruped.urdf",
    "romeo": "romeo_description/urdf/romeo.urdf",
    "simple_humanoid": "simple_humanoid_description/urdf/simple_humanoid.urdf",
    "simple_humanoid_classical": "simple_humanoid_description/urdf/simple_humanoid_classical.urdf",
    "so100": "so_arm_description/urdf/so100.urdf",
    "so101": "so_arm_description/urdf/so101.urdf",
    "solo12": "solo_description/robots/solo12.urdf",
    "solo8": "solo_description/robots/solo.urdf",
    "talos": "talos_data/robots/talos_reduced.urdf",
    "talos_arm": "talos_data/robots/talos_left_arm.urdf",
    "talos_box": "talos_data/robots/talos_reduced_box.urdf",
    "talos_full": "talos_data/robots/talos_full_v2.urdf",
    "talos_full_box": "talos_data/robots/talos_full_v2_box.urdf",
    "talos_legs": "talos_data/robots/talos_reduced.urdf",
    "tiago": "tiago_description/robots/tiago.urdf",
    "tiago_dual": "tiago_description/robots/tiago_dual.urdf",
    "tiago_no_hand": "tiago_description/robots/tiago_no_hand.urdf",
    "tiago_pro": "tiago_pro_description/robots/tiago_pro.urdf",
    "ur10": "ur_description/urdf/ur10_robot.urdf",
    "ur10_limited": "ur_description/urdf/ur10_joint_limited_robot.urdf",
    "ur3": "ur_description/urdf/ur3_robot.urdf",
    "ur3_gripper": "ur_description/urdf/ur3_gripper.urdf",
    "ur3_limited": "ur_description/urdf/ur3_joint_limited_robot.urdf",
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "ur5_gripper": "ur_description/urdf/ur5_gripper.urdf",
    "ur5_limited": "ur_description/urdf/ur5_joint_limited_robot.urdf",
    "xarm7": "xarm_description/urdf/xarm7.urdf",
    "z1": "z1_description/urdf/z1.urdf",
}


@dataclass(frozen=True)
class RobotSource:
    """Where a robot's URDF is: the file, the package directory its ``package://`` URIs
    resolve against, and the package's version."""

    name: str
    urdf: Path
    package_dir: Path
    version: str

    def record(self) -> dict[str, str]:
        """What solution.json records of the robot's origin."""
        return {"package": PACKAGE, "version": self.version}


def installed_package() -> tuple[Path, str] | None:
    """The installed example-robot-data's package directory (``cmeel.prefix/share``) and
    version, or None when it is not installed."""
    try:
        distribution = importlib.metadata.distribution(PACKAGE)
    except importlib.metadata.PackageNotFoundError:
        return None
    share = Path(str(distribution.locate_file(SHARE)))
    if not (share / PACKAGE / "robots").is_dir():
        return None
    return share, distribution.version


def resolve_robot(name: str, *, file: str | None = None,
                  field: str = "model.robot") -> RobotSource:
    """The URDF of the example-robot-data robot ``name`` (unknown names, a missing package or
    a robot this version lacks: one-line errors)."""
    if name not in CATALOGUE:
        close = difflib.get_close_matches(name, list(CATALOGUE), n=4, cutoff=0.6)
        hint = f"close matches: {', '.join(close)}; " if close else ""
        raise InputError(f"unknown robot '{name}' ({hint}`planner robots` lists all "
                         f"{len(CATALOGUE)})", file=file, field=field)
    package = installed_package()
    if package is None:
        raise InputError(f"robot '{name}' needs the {PACKAGE} package, which is not "
                         f"installed: {INSTALL}", file=file, field=field)
    share, version = package
    urdf = share / PACKAGE / "robots" / CATALOGUE[name]
    if not urdf.is_file():
        raise InputError(f"robot '{name}' is not in the installed {PACKAGE} {version} (no "
                         f"{CATALOGUE[name]})", file=file, field=field)
    return RobotSource(name=name, urdf=urdf, package_dir=share, version=version)


def available() -> list[tuple[str, str, bool]]:
    """(name, URDF inside the package, whether the installed package has it) of every robot
    of the catalogue; all False without the package."""
    package = installed_package()
    robots = None if package is None else package[0] / PACKAGE / "robots"
    return [(name, rel, robots is not None and (robots / rel).is_file())
            for name, rel in CATALOGUE.items()]


def search_dirs(package_dirs: list[Path] | tuple[Path, ...] = ()) -> list[Path]:
    """Where ``package://`` URIs are looked up, in order: ``package_dirs`` (a case's own and
    its robot's), ROS_PACKAGE_PATH, AMENT_PREFIX_PATH's share folders, example-robot-data."""
    dirs = [Path(d) for d in package_dirs]
    dirs += [Path(d) for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    dirs += [Path(d) / "share" for d in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
             if d]
    package = installed_package()
    if package is not None:
        dirs.append(package[0])
    return list(dict.fromkeys(dirs))


def resolve_uri(uri: str, urdf: Path, package_dirs: list[Path] | tuple[Path, ...] = ()
                ) -> Path | None:
    """The file a URDF's mesh ``filename`` names: ``package://PKG/PATH`` in the first search
    directory that has it (else in the URDF's ancestor folder named PKG), ``file://PATH`` as
    is, a relative path next to the URDF; None when there is no such file."""
    if uri.startswith("package://"):
        relative = uri.removeprefix("package://")
        for directory in search_dirs(package_dirs):
            candidate = directory / relative
            if candidate.is_file():
                return candidate
        package, _, rest = relative.partition("/")  # last: a URDF inside its own package
        for directory in Path(urdf).resolve().parents:
            if directory.name == package and (directory / rest).is_file():
                return directory / rest
        return None
    path = Path(uri.removeprefix("file://"))
    path = path if path.is_absolute() else urdf.parent / path
    return path if path.is_file() else None
