"""``rmptree bench``: median timings of the hot path, printed as a table (a benchmark, never a test).

Times are the process's CPU time (``time.process_time``): on a shared machine the wall clock also counts the
time the scheduler gives other jobs (``--wall`` measures that instead).

Suites:
- ``record``: what recording a Panda rollout at the default display rate adds to its control loop.
- ``robot``: one ``Tree.resolve`` on the Panda with the ``presets.reach`` tree plus its ~50 collision spheres
  (no obstacles), with the breakdown: kinematics, sphere map, leaves, solve.
- ``world``: one ``Tree.resolve`` on the Panda with ``presets.reach(robot, target, world=...)`` (its ~50
  spheres against the world's obstacles, influence 0.3 m) for worlds of 10, 100 and 1000 random spheres and
  boxes, most far from the arm and a few within reach; then the growth with obstacles near the arm.
- ``speed``: the core, robot and world cases in one table with their spread, plus the time against the
  number of obstacles and of spheres (``rmptree.bench_speed``; a JSON and a plot in examples/benchmarks/).
- ``core``: one ``Tree.resolve`` on (a) the RMPflow 2-D example (1 goal, 1 obstacle, 1 damper) and (b) a
  10-robot formation (a 20-D root, a 2-D node per robot with a GoalAttractor, one node per robot pair (45)
  with a CollisionAvoidance on ‖yᵢ − yⱼ‖/R − 1). The reference numpy RMPflow takes 113 µs and 4.3 ms.
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from collections.abc import Callable

import numpy as np

from . import leaves, maps
from .tree import Tree


def point_example() -> tuple[Tree, np.ndarray, np.ndarray]:
    """The RMPflow paper's 2-D example: goal attractor, one circular obstacle, a damper."""
    goal = np.array([-2.5, -2.5])
    tree = Tree(dim=2)
    tree.root.add(maps.Affine(np.eye(2), -goal)).add(leaves.GoalAttractor())
    tree.root.add(maps.Distance(center=[0.0, 0.0], radius=1.0)).add(leaves.CollisionAvoidance(epsilon=0.2))
    tree.root.add(leaves.Damper(w=0.1, eta=1.0))
    return tree, np.array([2.5, 2.5]), np.array([-1.0, -1.2])


def formation(n_robots: int = 10, seed: int = 0) -> tuple[Tree, np.ndarray, np.ndarray]:
    """n planar robots in one 2n-D root: a goal per robot and collision avoidance for every pair.

    Each pair's distance is the chain y ↦ yᵢ − yⱼ (an Affine 2 × 2n) then ‖·‖/R − 1 (Distance, R = 1).
    """
    rng = np.random.default_rng(seed)
    dim = 2 * n_robots
    tree = Tree(dim=dim)
    goals = rng.uniform(-5, 5, size=(n_robots, 2))
    for i in range(n_robots):
        robot = tree.root.add(maps.Select([2 * i, 2 * i + 1]), name=f"robot{i}")
        robot.add(maps.Affine(np.eye(2), -goals[i]), name="goal").add(leaves.GoalAttractor())
    for i, j in itertools.combinations(range(n_robots), 2):
        D = np.zeros((2, dim))
        D[:, 2 * i : 2 * i + 2] = np.eye(2)
        D[:, 2 * j : 2 * j + 2] = -np.eye(2)
        pair = tree.root.add(maps.Affine(D), name=f"pair{i}-{j}")
        pair.add(maps.Distance(center=[0.0, 0.0], radius=1.0)).add(leaves.CollisionAvoidance(epsilon=1e-8))
    q = rng.uniform(-5, 5, size=dim)
    qd = rng.normal(size=dim)
    return tree, q, qd


# The clock of every timing: the process's CPU time, so that time the scheduler gives other jobs on a shared
# machine is not counted (on a quiet machine it equals wall time); ``--wall`` switches to time.perf_counter.
_clock = time.process_time


def median_us(
    fn: Callable[[], object], *, repeat: int = 7, min_time: float = 0.2, record: list | None = None
) -> float:
    """Median over ``repeat`` batches of the time per call, in µs (each batch runs ≥ ``min_time`` / 4 s of the
    bench's clock: the process's CPU time, or wall time with ``--wall``); ``record`` gets every batch's."""
    clock = _clock
    fn()
    number = 1
    while True:
        start = clock()
        for _ in range(number):
            fn()
        if clock() - start >= min_time / 4:
            break
        number *= 4
    samples = []
    for _ in range(repeat):
        start = clock()
        for _ in range(number):
            fn()
        samples.append((clock() - start) / number * 1e6)
    if record is not None:
        record.extend(samples)
    return statistics.median(samples)


def bench_core() -> list[tuple[str, float, float, float]]:
    rows = []
    for label, build, reference, target in (
        ("(a) 2-D example: 1 goal, 1 obstacle, damper", point_example, 113.0, 25.0),
        ("(b) 10-robot formation: 20-D, 10 goals, 45 pairs", formation, 4300.0, 400.0),
    ):
        tree, q, qd = build()
        rows.append((label, median_us(lambda t=tree, q=q, qd=qd: t.resolve(q, qd)), reference, target))
    return rows


def panda_reach_tree():
    """The Panda with ``presets.reach`` plus its collision spheres as one LinkSpheres node (no obstacles)."""
    from . import presets, robots

    robot = robots.load("panda")
    target = maps.FramePosition(robot).value(robot.q0) + np.array([0.1, -0.2, -0.1])
    tree = presets.reach(robot, target)
    spheres = tree.root.add(maps.LinkSpheres(robot), name="spheres")
    spheres.add(leaves.Damper(w=1e-3, eta=0.0))  # a leaf, so the node is evaluated (obstacles come later)
    rng = np.random.default_rng(0)
    q = np.clip(robot.q0 + 0.1 * rng.normal(size=robot.dof), robot.lower, robot.upper)
    return tree, robot, q, 0.3 * rng.normal(size=robot.dof)


def bench_robot() -> list[tuple[str, float, float, float]]:
    """One resolve on the Panda reach tree with ~50 spheres, and where its time goes."""
    from .tree import _Record, _solve_metric

    tree, robot, q, qd = panda_reach_tree()
    spheres = next(n.map for n in tree.nodes() if isinstance(n.map, maps.LinkSpheres))

    def step():
        robot._key = None  # a new state every control step: the kinematics is part of the cost
        tree.resolve(q, qd)

    total = median_us(step)

    def kinematics():
        robot._key = None  # force the pinocchio call and the state arrays
        robot.state(q, qd)

    kin = median_us(kinematics)
    robot.state(q, qd)
    sph = median_us(lambda: spheres.evaluate(q, qd))
    rec = _Record(tree, tree._compiled(), q, qd, 2)
    states = [(leaf, rec.xs[i], rec.xds[i]) for i, leaf in tree._compiled().leaves]
    leaf_time = median_us(lambda: [leaf.evaluate(x, xd) for leaf, x, xd in states])
    M, f = rec.root_metric, rec.root_force
    solve = median_us(lambda: _solve_metric(M, f, tree.rcond, tree.damping, rec.floor))
    label = f"Panda reach tree + {len(spheres.radii)} spheres"
    return [
        (f"{label}: resolve", total, float("nan"), 100.0),
        ("  kinematics (pinocchio + shared state)", kin, float("nan"), float("nan")),
        ("  LinkSpheres map (batched, state cached)", sph, float("nan"), float("nan")),
        ("  leaves", leaf_time, float("nan"), float("nan")),
        ("  metric solve", solve, float("nan"), float("nan")),
        (
            "  the rest: other maps, pullback, checks",
            total - kin - sph - leaf_time - solve,
            float("nan"),
            float("nan"),
        ),
    ]


def random_world(robot, q, n_obstacles: int, n_near: int, seed: int = 0):
    """A World of ``n_obstacles`` random spheres and boxes (seeded): ``n_near`` of them placed 2–20 cm from
    a collision sphere of the robot at q (so within a 0.3 m influence), the rest 1.5–6 m from the base."""
    from .world import Box, Sphere, World

    rng = np.random.default_rng(seed)
    centres = maps.LinkSpheres(robot).value(q).reshape(-1, 3)
    radii = robot.spheres.radii
    base = robot.base_pose[:3, 3]
    obstacles = []
    for k in range(n_obstacles):
        size = rng.uniform(0.03, 0.15)
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        if k < n_near:  # next to a sphere of the arm, outside it: a few active pairs
            i = rng.integers(len(radii))
            centre = centres[i] + direction * (radii[i] + size * np.sqrt(3) + rng.uniform(0.02, 0.2))
        else:
            centre = base + direction * rng.uniform(1.5, 6.0)
        if rng.random() < 0.5:
            obstacles.append(Sphere(centre, size))
        else:
            Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
            Q = Q * np.sign(np.diag(R))
            Q = Q if np.linalg.det(Q) > 0 else -Q
            obstacles.append(Box(centre, 2 * size * rng.uniform(0.5, 1.0, size=3), rotation=Q))
    return World(obstacles)


WORLD_INFLUENCE = 0.3  # m, the reach of obstacle avoidance in the world suite


def panda_world_tree(n_obstacles: int | None, n_near: int, seed: int = 0):
    """The Panda ``presets.reach`` tree avoiding a :func:`random_world` (its ``obstacles`` node and leaf; no
    world for ``n_obstacles=None``), at the configuration of :func:`panda_reach_tree`."""
    from . import presets, robots

    robot = robots.load("panda")
    rng = np.random.default_rng(0)
    q = np.clip(robot.q0 + 0.1 * rng.normal(size=robot.dof), robot.lower, robot.upper)
    qd = 0.3 * rng.normal(size=robot.dof)
    target = maps.FramePosition(robot).value(robot.q0) + np.array([0.1, -0.2, -0.1])
    world = None if n_obstacles is None else random_world(robot, q, n_obstacles, n_near, seed)
    tree = presets.reach(robot, target, world=world, influence=None if world is None else WORLD_INFLUENCE)
    return tree, robot, q, qd


def bench_world() -> list[tuple[str, float, float, float]]:
    """One resolve on the Panda reach tree avoiding 10, 100, 1000 obstacles (3 near the arm), then with more
    obstacles near the arm; each label gives the active (sphere, obstacle) pairs."""
    nan = float("nan")

    def timed(tree, robot, q, qd):
        def step():
            robot._key = None  # a new state every control step: the kinematics is part of the cost
            tree.resolve(q, qd)

        return median_us(step)

    rows = [("Panda reach tree, no world (reference)", timed(*panda_world_tree(None, 0)), nan, nan)]
    for label, n, near, target in (
        ("(a)", 10, 3, 150.0),
        ("(b)", 100, 3, 300.0),
        ("(c)", 1000, 3, 2000.0),
        ("", 100, 0, nan),
        ("", 100, 10, nan),
        ("", 100, 30, nan),
        ("", 1000, 30, nan),
        ("", 1000, 100, nan),
    ):
        tree, robot, q, qd = panda_world_tree(n, near, seed=n + near)
        tree.resolve(q, qd)
        pairs = len(tree.nodes_by_name["obstacles"].map.pairs[0])
        name = f"{n} obstacles, {near} near: {pairs} pairs"
        rows.append((f"{label} {name}" if label else f"  {name}", timed(tree, robot, q, qd), nan, target))
    return rows


def bench_record(runs: int = 9) -> list[tuple[str, float, float, float]]:
    """What recording costs a robot rollout: the Panda reach tree, 1440 steps at 1/240 s, with and without a
    Recorder at the default display rate (30 frames per simulated second). Runs come in back-to-back pairs,
    their order alternating, and the overhead is the median of the pairs' ratios: on a shared machine the
    speed drifts between runs more than recording costs. A third row times the recorder's own work inside
    the loop (its ``on_step``), which that drift leaves out."""
    import tempfile
    from pathlib import Path

    from . import presets, robots
    from .record import Recorder, display_every
    from .rollout import rollout

    robot = robots.load("panda")
    target = maps.FramePosition(robot).value(robot.q0) + np.array([0.1, -0.2, -0.1])
    dt, steps = 1 / 240, 1440
    plain, loop, close = [], [], []
    with tempfile.TemporaryDirectory() as folder:

        def run_plain():
            tree = presets.reach(robot, target)
            start = _clock()
            rollout(tree, robot.q0, dt=dt, steps=steps)
            plain.append(_clock() - start)

        def run_recorded(k):
            tree = presets.reach(robot, target)
            rec = Recorder(Path(folder) / f"run{k}.rrd", every=display_every(dt))
            on_step = rec.robot_logger(robot, tree)  # the static meshes go out here, before the loop
            start = _clock()
            rollout(tree, robot.q0, dt=dt, steps=steps, on_step=on_step)
            mid = _clock()
            rec.close()
            loop.append(mid - start)
            close.append(_clock() - mid)

        def run_inside():  # the time spent inside the recorder's on_step, which drift between runs leaves out
            tree = presets.reach(robot, target)
            rec = Recorder(Path(folder) / "inside.rrd", every=display_every(dt))
            on_step, spent = rec.robot_logger(robot, tree), [0.0]

            def timed(*args):
                start = _clock()
                on_step(*args)
                spent[0] += _clock() - start

            rollout(tree, robot.q0, dt=dt, steps=steps, on_step=timed)
            rec.close()
            inside.append(spent[0])

        inside: list[float] = []
        run_plain()  # warm-up: imports, caches
        plain.clear()
        for _ in range(3):
            run_inside()
        for k in range(runs):
            if k % 2:
                run_recorded(k)
                run_plain()
            else:
                run_plain()
                run_recorded(k)
    per_step = 1e6 / (steps + 1)
    base, rec_loop, rec_close = (statistics.median(v) * per_step for v in (plain, loop, close))
    overhead = statistics.median(b / a - 1 for a, b in zip(plain, loop)) * 100
    in_step = statistics.median(inside) * per_step
    return [
        ("Panda reach rollout step, not recorded", base, float("nan"), float("nan")),
        (f"  recorded at 30 fps (+{overhead:.1f} % paired)", rec_loop, float("nan"), 1.1 * base),
        (
            f"  of which inside the recorder (+{in_step / base * 100:.1f} %)",
            in_step,
            float("nan"),
            float("nan"),
        ),
        (
            f"  closing the recording, per step (+{rec_close / base * 100:.1f} %)",
            rec_close,
            float("nan"),
            float("nan"),
        ),
    ]


SUITES = {"core": bench_core, "robot": bench_robot, "world": bench_world, "record": bench_record}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="rmptree bench", description="Median timings of rmptree's hot path."
    )
    parser.add_argument("suite", nargs="?", default="core", choices=sorted([*SUITES, "speed"]))
    parser.add_argument(
        "--json", help="speed: where to write the table (default examples/benchmarks/speed.json)"
    )
    parser.add_argument(
        "--wall",
        action="store_true",
        help="time wall-clock (time.perf_counter) instead of the process's CPU time (time.process_time)",
    )
    args = parser.parse_args(argv)
    global _clock
    _clock = time.perf_counter if args.wall else time.process_time
    if args.suite == "speed":  # every suite's resolve in one table, its spread, the scaling; a JSON kept
        from . import bench_speed

        return bench_speed.main(args.json)
    rows = SUITES[args.suite]()
    what = "median time per rollout step" if args.suite == "record" else "median time per Tree.resolve"
    clock = "wall time" if args.wall else "CPU time"
    print(f"rmptree bench {args.suite}: {what} ({clock})")
    print(f"{'case':<52} {'median µs':>10} {'reference µs':>13} {'target µs':>10}")
    for label, us, ref, target in rows:
        ref_s = f"{ref:>13.0f}" if np.isfinite(ref) else f"{'':>13}"
        tgt_s = f"{target:>10.0f}" if np.isfinite(target) else f"{'':>10}"
        print(f"{label:<52} {us:>10.1f} {ref_s} {tgt_s}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
