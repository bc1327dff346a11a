"""Command-line interface: ``ferroqp <command>`` or ``python -m ferroqp <command>``.

Each command is a subparser whose ``run`` default receives the parsed arguments and
returns the exit code.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from typing import Any

from . import __version__
from .bench.command import add_arguments as _bench_arguments


def _demo(args: argparse.Namespace) -> int:
    from .demo import run

    return run(steps=args.steps, eps=args.eps)


CPU_FRAME_SECONDS = 0.27
"""Measured wall time (s) of one 640 × 480 frame rendered offscreen without a GPU (Mesa's
software rasterizer through EGL) on this project's 2-core machine, without shadows and
reflections; with them, :data:`CPU_SHADOW_FRAME_SECONDS`."""

CPU_SHADOW_FRAME_SECONDS = 1.3


def _error(command: str, message: str) -> int:
    print(f"ferroqp {command}: error: {message}", file=sys.stderr)
    return 2


def _option(parse: Callable[[str], Any]) -> Callable[[str], Any]:
    """An argparse type from a parser that raises ValueError naming the option: argparse
    then reports the message (on stderr, exit status 2)."""

    def convert(text: str) -> Any:
        try:
            return parse(text)
        except ValueError as err:
            raise argparse.ArgumentTypeError(str(err)) from err

    convert.__name__ = getattr(parse, "__name__", "value")
    return convert


def _goal(text: str) -> tuple[float, ...]:
    """``X,Y`` or ``X,Y,THETA``; without THETA the heading is None (set from the start)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) not in (2, 3) or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--goal must look like X,Y or X,Y,THETA (m, m, rad), got {text!r}")
    return values


def _fixed_obstacle(text: str) -> Any:
    from .gait.obstacles import Obstacle

    return Obstacle.parse(text)


def _moving_obstacle(text: str) -> Any:
    from .gait.obstacles import Obstacle

    return Obstacle.parse_moving(text)


def _sim_imports(command: str) -> tuple[Any, ...] | int:
    try:
        from .sim import render, report
        from .sim.walk import Push, WalkConfig, walk
    except ModuleNotFoundError as err:
        return _error(command, f"it needs the sim extra (pip install ferroqp[sim]): {err}")
    return render, report, Push, WalkConfig, walk


def _video(args: argparse.Namespace, render: Any, command: str) -> tuple[Any, int]:
    """The video options, or None; a non-zero status when they are malformed."""
    if not args.video:
        return None, 0
    try:
        video = render.Video.parse_size(args.video_size, args.video_fps, args.video_shadows)
    except ValueError as err:
        return None, _error(command, str(err))
    why = render.unavailable()
    if why is not None:
        print(
            f"ferroqp {command}: --video: offscreen rendering is not available ({why}); "
            "no video written",
            file=sys.stderr,
        )
        return None, 0
    return video, 0


def _headless_video(args: argparse.Namespace) -> None:
    if args.video and "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"  # headless: offscreen rendering through EGL


def _walk(args: argparse.Namespace) -> int:
    _headless_video(args)
    imported = _sim_imports("walk")
    if isinstance(imported, int):
        return imported
    render, report, Push, WalkConfig, walk = imported
    goal = args.goal
    if goal is not None and len(goal) == 2:
        goal = (*goal, math.atan2(goal[1], goal[0]))  # heading: the direction from the start
    seconds = args.seconds if args.seconds is not None else (60.0 if goal else 20.0)
    try:
        cfg = WalkConfig(
            speed=args.speed,
            lateral=args.lateral,
            turn=args.turn,
            seconds=seconds,
            method=args.method,
            tail=args.tail,
            auto_footsteps=args.auto_footsteps,
            pushes=[Push.parse(p) for p in args.push],
            tracker=args.tracker,
            qp_method=args.qp_method,
            state_feedback=args.state_feedback,
            goal=goal,
            obstacles=list(args.obstacle),
            moving_obstacle=args.moving_obstacle,
            evade=None if args.evade == "none" else args.evade,
            multi_mass=args.multi_mass,
        )
    except ValueError as err:
        return _error("walk", str(err))
    video, status = _video(args, render, "walk")
    if status:
        return status
    result = walk(cfg, progress=True, render=video)
    print(report.summary(result.metrics))
    if args.json:
        report.write_json(result.metrics, args.json)
    if args.out:
        for f in report.write_plots(result, args.out):
            print(f"wrote {f}")
    if video is not None:
        print(render.write_video(result.log.frames, args.video, video.fps))
    return 1 if result.metrics["fell"] else 0


def _chase(args: argparse.Namespace) -> int:
    _headless_video(args)
    imported = _sim_imports("chase")
    if isinstance(imported, int):
        return imported
    render, report = imported[:2]
    from .sim.chase import ChaseConfig, chase

    try:
        cfg = ChaseConfig(
            seconds=args.seconds,
            pursuer_speed=args.pursuer_speed,
            evader_speed=args.evader_speed,
            capture_radius=args.capture_radius,
            **({"obstacles": list(args.obstacle)} if args.obstacle else {}),
        )
    except ValueError as err:
        return _error("chase", str(err))
    video, status = _video(args, render, "chase")
    if status:
        return status
    result = chase(cfg, progress=True, render=video)
    print(report.summary(result.metrics))
    if args.json:
        report.write_json(result.metrics, args.json)
    if args.out:
        for f in report.write_chase_plots(result, args.out):
            print(f"wrote {f}")
    if video is not None:
        print(render.write_video(result.logs["pursuer"].frames, args.video, video.fps))
    return 1 if result.metrics["pursuer_fell"] or result.metrics["evader_fell"] else 0


def _video_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--video",
        metavar="FILE",
        help="render offscreen into this video (mp4 with imageio-ffmpeg, else an animated "
        "GIF beside it). Without a GPU MuJoCo renders on the CPU: measured "
        f"{CPU_FRAME_SECONDS} s per frame on a 2-core machine, so 20 s of walking at 25 "
        "frames/s adds about 2.5 min; --video-fps sets the cost",
    )
    parser.add_argument(
        "--video-size",
        default="640x480",
        metavar="WxH",
        help="video frame size in pixels (default 640x480; on the CPU a smaller frame is "
        "hardly cheaper)",
    )
    parser.add_argument(
        "--video-fps",
        type=float,
        default=25.0,
        metavar="FPS",
        help="video frames per second of simulated time (default 25)",
    )
    parser.add_argument(
        "--video-shadows",
        action="store_true",
        help=f"render shadows and the floor's reflection (on the CPU {CPU_SHADOW_FRAME_SECONDS} s "
        "per frame instead)",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog="ferroqp", description="ferroqp: convex QP solvers with a Rust core."
    )
    parser.add_argument("--version", action="version", version=f"ferroqp {__version__}")
    commands = parser.add_subparsers(title="commands", dest="command", required=True)

    demo = commands.add_parser(
        "demo",
        help="solve a condensed MPC QP with ferroqp (and OSQP if installed) and time it",
        description="Closed-loop MPC of a planar double integrator (N = 20, 40 variables, "
        "input and state constraints), solved warm-started at every step.",
    )
    demo.add_argument("--steps", type=int, default=200, help="closed-loop steps (default 200)")
    demo.add_argument(
        "--eps", type=float, default=1e-5, help="eps_abs = eps_rel for both solvers (default 1e-5)"
    )
    demo.set_defaults(run=_demo)

    bench = commands.add_parser(
        "bench",
        help="benchmark qpsolvers backends (ferroqp's included) on a folder of problems",
        usage="ferroqp bench --problems DIR --solvers NAMES --out DIR [options]\n"
        "       ferroqp bench generate --out DIR [--families NAME ...] [--snapshots N] "
        "[--reference SOLVER]",
        description="Solve every problem of --problems with every solver of --solvers with "
        "qpbenchmark's settings and success rule for --accuracy; write results.csv, "
        "report.md and a performance profile into --out. --problems, --solvers and --out "
        "are required. 'ferroqp bench generate --out DIR' writes the MPC problem families "
        "instead (see 'ferroqp bench generate --help').",
    )
    _bench_arguments(bench)

    walk = commands.add_parser(
        "walk",
        help="walk the MuJoCo Unitree G1 with IS-MPC: a velocity, a goal, among obstacles "
        "(needs the sim extra)",
        description="Closed-loop gait of the MuJoCo G1. The robot first stands 1 s on its "
        "initial stance, lowering its CoM to walking height; then the gait generator (IS-MPC, "
        "or Kajita's preview control) is re-solved every 10 ms from the measured CoM state and "
        "the inverse-dynamics whole-body QP (or the kinematic pseudoinverse scheme) tracks it "
        "through the position servos. By default the robot walks a velocity command; --goal "
        "walks to a pose and stops there, --obstacle adds fixed obstacles to walk around, "
        "--moving-obstacle one to evade. The metrics are printed (and written by --json); "
        "--out writes plots. The exit status is 1 if the robot fell.",
    )
    walk.add_argument("--speed", type=float, default=0.2, help="forward speed in m/s (default 0.2)")
    walk.add_argument("--lateral", type=float, default=0.0, help="lateral speed in m/s (default 0)")
    walk.add_argument("--turn", type=float, default=0.0, help="turning rate in rad/s (default 0)")
    walk.add_argument(
        "--seconds",
        type=float,
        default=None,
        metavar="S",
        help="walking time in s after the 1 s settle (default 20; with --goal the longest the "
        "walk may take, default 60: it ends 2 s after the robot stands at the goal)",
    )
    walk.add_argument(
        "--method",
        choices=("ismpc", "preview"),
        default="ismpc",
        help="gait generator: ismpc, IS-MPC (default), or preview, Kajita's preview control "
        "(the baseline; velocity walks only)",
    )
    walk.add_argument(
        "--tail",
        choices=("truncated", "periodic", "anticipative"),
        default="periodic",
        help="tail of IS-MPC's stability constraint: the ZMP beyond the control horizon taken "
        "as zero motion (truncated), as a repetition of the horizon (periodic, default), or "
        "from the footstep plan (anticipative)",
    )
    walk.add_argument(
        "--auto-footsteps",
        action="store_true",
        help="footstep positions as IS-MPC variables (always so with --goal and obstacles)",
    )
    walk.add_argument(
        "--multi-mass",
        action="store_true",
        help="IS-MPC on the two-mass model: the swing leg's planned motion as a known ZMP "
        "disturbance (Scianca et al., Humanoids 2017; velocity walks)",
    )
    walk.add_argument(
        "--push",
        action="append",
        default=[],
        metavar="t=5.0,fy=40,dur=0.1",
        help="external force on the torso: start time s, force fx/fy N, duration s (repeatable)",
    )
    walk.add_argument(
        "--goal",
        type=_option(_goal),
        default=None,
        metavar="X,Y[,THETA]",
        help="walk to this CoM position (m) and heading (rad; default: the direction from the "
        "start) and stop there (walk-to IS-MPC with the CoM-goal cost)",
    )
    walk.add_argument(
        "--obstacle",
        type=_option(_fixed_obstacle),
        action="append",
        default=[],
        metavar="X,Y,R",
        help="a fixed disc obstacle of radius R m centred at (X, Y) m (repeatable)",
    )
    walk.add_argument(
        "--moving-obstacle",
        type=_option(_moving_obstacle),
        default=None,
        metavar='"x=..,y=..,vx=..,vy=..,r=.."',
        help="a disc obstacle moving at constant velocity (m, m/s, from the start of walking), "
        "evaded as --evade says once it comes within 2 m",
    )
    walk.add_argument(
        "--evade",
        choices=("back", "aside", "none"),
        default="back",
        help="evasion of the moving obstacle: back (face it and back away, default), aside "
        "(back away at right angles to the line of sight) or none",
    )
    walk.add_argument(
        "--tracker",
        choices=("dynamic", "kinematic"),
        default="dynamic",
        help="whole-body tracking: dynamic, the inverse-dynamics QP on the measured robot "
        "(default), or kinematic, the pseudoinverse scheme with servo feedforward",
    )
    walk.add_argument(
        "--qp-method",
        choices=("admm", "nnls", "gpad"),
        default=None,
        help="ferroqp method for the gait QP (default: nnls; admm with --state-feedback 0)",
    )
    walk.add_argument(
        "--state-feedback",
        type=float,
        default=None,
        metavar="W",
        help="weight 0..1 of the measured CoM state in the state the generator is re-solved "
        "from each tick (default: 1 for ismpc, 0 for preview)",
    )
    walk.add_argument("--out", metavar="DIR", help="directory for the plots (none by default)")
    walk.add_argument("--json", metavar="FILE", help="write the metrics as JSON here")
    _video_arguments(walk)
    walk.set_defaults(run=_walk)

    chase = commands.add_parser(
        "chase",
        help="pursuit-evasion between two MuJoCo G1s among obstacles (needs the sim extra)",
        description="Two G1s in one scene, each with its own IS-MPC and inverse-dynamics "
        "tracker, re-planned every 10 ms from the other's measured position (after 1 s "
        "standing): the pursuer intercepts, the evader walks backwards away from it, both "
        "turning their footsteps away from the obstacles (De Simone et al., IROS 2017). The "
        "chase ends at capture, when a robot falls, or after --seconds. The pursuer starts "
        "at (-2.5, 0) facing +x, the evader at the origin facing it. The exit status is 1 if "
        "a robot fell.",
    )
    chase.add_argument(
        "--seconds", type=float, default=60.0, metavar="S",
        help="longest chase in s after the 1 s settle (default 60)",
    )  # fmt: skip
    chase.add_argument(
        "--pursuer-speed", type=float, default=0.3, metavar="V",
        help="pursuer's walking speed in m/s (default 0.3)",
    )  # fmt: skip
    chase.add_argument(
        "--evader-speed", type=float, default=0.2, metavar="V",
        help="evader's walking speed in m/s, backwards (default 0.2)",
    )  # fmt: skip
    chase.add_argument(
        "--obstacle",
        type=_option(_fixed_obstacle),
        action="append",
        default=[],
        metavar="X,Y,R",
        help="a fixed disc obstacle (repeatable; default: two of radius 0.3 m at "
        "(-1.3, -0.1) and (2.0, 0.15))",
    )
    chase.add_argument(
        "--capture-radius", type=float, default=0.5, metavar="R",
        help="the pursuer captures when the CoMs come closer than R m (default 0.5)",
    )  # fmt: skip
    chase.add_argument("--out", metavar="DIR", help="directory for the plots (none by default)")
    chase.add_argument("--json", metavar="FILE", help="write the metrics as JSON here")
    _video_arguments(chase)
    chase.set_defaults(run=_chase)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (default: ``sys.argv[1:]``), run the command and return its exit code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    args = build_parser().parse_args(argv)
    # The equivalent console command, for reports (`python -m ferroqp.bench` included).
    args.command_line = shlex.join(["ferroqp", *argv])
    return args.run(args)
