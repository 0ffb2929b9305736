"""Spinning a node, for every node of the project (robot, simulator, emulator).

The EventsExecutor of this rclpy (experimental in Jazzy) is several times faster here, but its
blocking spin() / spin_once() without a timeout never dispatch anything and ignore Ctrl-C; with
it we call spin_once with a timeout, which blocks in the middleware until work arrives (no busy
loop) and returns at least every 0.2 s so that shutdown is seen.
DPSO_EXECUTOR=single in the environment forces the SingleThreadedExecutor."""
import gc
import os

import rclpy
from rclpy.executors import (ExternalShutdownException, MultiThreadedExecutor,
                             SingleThreadedExecutor)


def make_executor():
    if os.environ.get('DPSO_EXECUTOR', '') == 'single':
        return SingleThreadedExecutor()
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except Exception:  # noqa: BLE001 - older rclpy, or it failed to construct
        return SingleThreadedExecutor()


def spin(node, executor=None):
    """rclpy.spin(node, executor), with the EventsExecutor work-around above."""
    executor = executor or make_executor()
    if isinstance(executor, (SingleThreadedExecutor, MultiThreadedExecutor)):
        rclpy.spin(node, executor)
        return
    executor.add_node(node)
    try:
        while executor.context.ok():
            executor.spin_once(timeout_sec=0.2)
    finally:
        executor.remove_node(node)


def run_node(make_node, args=None, on_exit=None):
    """main() of every node, the Jazzy shutdown pattern: init, spin until Ctrl-C or shutdown,
    then on_exit(node) (e.g. a last write of its counters), destroy the node, shut down."""
    rclpy.init(args=args)
    node = None
    try:
        node = make_node()
        gc.freeze()     # what exists now lives as long as the node: no collector scans of it
        spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            if on_exit is not None:
                on_exit(node)
            node.destroy_node()
        rclpy.try_shutdown()
