"""``liftsim replay <bag>``: play a bag back onto the ROS graph (the player node, in-process).

Options mirror ``ros2 bag play``: ``--rate``, ``--start`` (offset in s), ``--loop``,
``--topics``, ``--clock`` (publish the bag time on /clock, default 100 Hz), ``--delay`` and
``--wait-for-subscribers N`` (start once every played topic has N subscribers, up to 10 s). Ctrl-C or
SIGTERM stops playback; the exit status is 0 once every selected message is out (or when
a ``--loop`` playback is stopped), 130 when interrupted before that, 1 on an error.
"""

from __future__ import annotations

import argparse
import sys

from liftsim_ros.commands.argtypes import bounded_float, bounded_int, existing_path, topic_name

NAME = "replay"
HELP = "play a bag back onto the ROS graph"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", type=existing_path, help="bag directory (or one .mcap file)")
    p.add_argument("--rate", type=bounded_float(0.01, 100.0), default=1.0,
                   help="playback speed factor, 0.01..100 (default 1.0)")
    p.add_argument("--start", type=bounded_float(0.0, 1e7, unit="s"), default=0.0, metavar="S",
                   help="start this many seconds into the bag")
    p.add_argument("--loop", action="store_true", help="play again from the start offset, until interrupted")
    p.add_argument("--topics", nargs="+", type=topic_name, default=[], metavar="TOPIC",
                   help="only these topics (default all)")
    p.add_argument(
        "--clock",
        nargs="?",
        type=bounded_float(0.0, 1000.0, lo_open=True, unit="Hz"),
        const=100.0,
        default=0.0,
        metavar="HZ",
        help="publish the bag time on /clock (default 100 Hz when given) for use_sim_time nodes",
    )
    p.add_argument("--delay", type=bounded_float(0.0, 60.0, unit="s"), default=0.5, metavar="S",
                   help="wait for discovery first, 0..60 s (default 0.5 s)")
    p.add_argument("--wait-for-subscribers", type=bounded_int(0, 1000), default=0, metavar="N",
                   help="then wait (up to 10 s) until every played topic has N subscribers (default 0: no wait)")


def run(args: argparse.Namespace) -> int:
    from liftsim_ros.nodes import player as player_node  # rclpy loads here, not at --help
    from liftsim_ros.nodes.ros_env import SupervisedExecutor

    rclpy = player_node.rclpy
    with rclpy.init(signal_handler_options=player_node.SignalHandlerOptions.NO):
        node = player_node.Player(
            bag=args.bag,
            rate=args.rate,
            start_offset_s=args.start,
            loop=args.loop,
            topics=args.topics,
            clock_rate_hz=args.clock,
            delay_s=args.delay,
            wait_for_subscribers=args.wait_for_subscribers,
        )
        executor = SupervisedExecutor()
        executor.add_node(node)
        try:
            why = player_node.spin_until_stopped(executor, done=node.done.is_set)
        finally:
            node.stop()
            executor.remove_node(node)
            node.destroy_node()
        topics = ", ".join(node.topic_names)
        print(
            f"liftsim replay: {node.published} messages on {topics or 'no topics'} "
            f"({'finished' if why == 'done' else why}, {node.schedule.loops_completed} loops)",
            file=sys.stderr,
        )
        if node.error:
            print(f"liftsim replay: error: {node.error}", file=sys.stderr)
            return 1
        # a looping playback only ends by a signal: that is its normal end
        return 0 if why == "done" or args.loop else 130
