"""MotionBenchMaker's problems as benchmark scenarios (``rmptree bench mbm``).

Each problem (:mod:`rmptree.benchmark.motion.mbm`) becomes a full-pose
:class:`~rmptree.benchmark.motion.suites.Scenario`:
the start configuration, the goal pose of the robot's ``ee_frame`` at the goal configuration (reached within
1 cm and 0.1 rad), the goal configuration itself for methods that can use it, and the scene read from its
file. MotionBenchMaker's goals are grasps: the goal configuration's hand touches the object to grasp. By
default that object (every obstacle the hand's links touch at the goal, on the collision meshes) is removed
from the scene, as a grasp pipeline does before it plans the approach; ``keep_target=True`` keeps it and
names it in ``Scenario.grasp`` for methods that approach a grasp (``presets.reach(..., grasp=...)``).

A problem whose start, or goal once the grasped object is out, touches the scene is ``invalid`` (the reason
says which links and obstacles): it is reported and left out of the rates. Runs stop when they stall (no
progress for ``STALL`` s): a reactive policy in a local minimum does not leave it.
"""

from __future__ import annotations

from .mbm import DEFAULT_FOLDER, problems
from .suites import DT, STEPS, Scenario

STALL = 3.0  # s: a run whose errors do not come down for this long stops


def hand_links(robot) -> set[str]:
    """The links moved by the same joint as the robot's ``ee_frame``: the hand and (locked) fingers."""
    joint = robot.frame_on_joint(robot.ee_frame)[0]
    return {link for link in robot.link_names() if robot.frame_on_joint(link)[0] == joint}


def scenarios(
    folder=DEFAULT_FOLDER, families=None, per_family=None, *, keep_target: bool = False, robot=None
):
    """The problems of ``folder`` (``families``, ``per_family`` as :func:`~rmptree.benchmark.motion.mbm.problems`)
    as scenarios of the suite "mbm", seeds 0, 1, … in problem order; see the module docstring."""
    from ...contact_check import ContactChecker
    from .suites import robot as catalogue_robot

    bot = robot if robot is not None else catalogue_robot("panda")
    hand = hand_links(bot)
    checker = None
    out = []
    for seed, problem in enumerate(problems(folder, families, per_family, robot=bot)):
        world = problem.scene
        if checker is None:
            checker = ContactChecker(bot, world)
        checker.world = world
        removed, invalid = [], None
        start = checker.check(problem.start)
        if start.in_contact:
            invalid = f"the start touches {start.obstacle} with {start.link}"
        report = checker.check(problem.goal)
        while invalid is None and report.in_contact:
            if report.link in hand and report.obstacle not in removed:
                removed.append(report.obstacle)  # the object the goal grasps
                if keep_target:
                    break
                world.remove(report.obstacle)
                checker.world = world
                report = checker.check(problem.goal)
            else:
                invalid = f"the goal touches {report.obstacle} with {report.link}"
        pose = problem.goal_pose
        out.append(
            Scenario(
                suite="mbm",
                seed=seed,
                goal=tuple(float(v) for v in pose[:3, 3]),
                obstacles=(),
                dt=DT,
                steps=STEPS,
                robot=bot.name,
                orientation=tuple(float(v) for v in pose[:3, :3].reshape(-1)),
                start=tuple(float(v) for v in problem.start),
                goal_configuration=tuple(float(v) for v in problem.goal),
                scene_path=str(problem.scene_path),
                removed=() if keep_target else tuple(removed),
                grasp=removed[0] if keep_target and removed else None,
                problem=problem.name,
                invalid=invalid,
                stall=STALL,
            )
        )
    return out
