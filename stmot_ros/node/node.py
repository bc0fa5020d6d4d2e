"""``stmot_node`` / ``stmot node``: the process around the tracking node (:mod:`stmot_ros.node.tracker_node`).

``-h`` / ``--help`` prints the topics and parameters (:mod:`stmot_ros.node.usage`) without importing rclpy, so
no DDS participant is made. Otherwise :func:`main` runs the node until SIGINT or SIGTERM and exits 0: the
signals only set a stop request (:func:`stmot_ros.runtime.stop_signals`; rclpy's own signal handlers are off),
which is looked at between steps - after the imports, after ``rclpy.init``, after the node is made and between
executor passes - so a signal at any moment ends the step under way (a frame being tracked, a publisher being
created) and then the process, with the context still valid: the frames the output lag holds are published,
the node destroyed, and nothing raises. The node refuses to start (one line, exit code 2) when a parameter is
invalid or the installed message layouts are not the ones its CDR reader and encoder assume
(:mod:`stmot_ros.node.layout_check`).

Only the interpreter's own start, before :func:`main` runs, cannot be covered: a SIGTERM then ends the process
as it ends any program that has not yet set a handler.
"""
from __future__ import annotations

import sys
from typing import Sequence

from stmot_ros.errors import StmotError
from stmot_ros.runtime import StopRequest, stop_signals


def default_dds_profile() -> None:
    """Use the shipped Fast DDS profile (large shared-memory segment) unless the user chose one."""
    from stmot_ros.replay.fastdds import use_shm_profile
    try:
        use_shm_profile()
    except StmotError as e:  # an installed copy without the profile: Fast DDS defaults, said once
        print(f"stmot_node: warning: {e}; using the Fast DDS defaults", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``stmot_node`` / ``stmot node``: ROS arguments (``--ros-args ...``) are passed on."""
    args = list(sys.argv if argv is None else ["stmot_node", *argv])
    from stmot_ros.node.usage import help_text, wants_help
    if wants_help(args[1:]):
        sys.stdout.write(help_text())
        return 0
    with stop_signals() as stop:
        return _run(args, stop)


def _run(args: list[str], stop: StopRequest) -> int:
    """Start-up, spin and shut down, each step only while no stop was requested."""
    from stmot_ros.runtime import prefault_heap, reuse_large_buffers, single_threaded_blas
    default_dds_profile()
    single_threaded_blas()
    heap_reused = reuse_large_buffers()
    import gc

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from msg_adapters.errors import LayoutError
    from stmot_ros.errors import ConfigError
    from stmot_ros.node.tracker_node import StmotNode
    if stop:
        return 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as e:  # rcl's RCLError: e.g. a -p value that is not YAML; say what ROS said, on one line
        print(f"stmot_node: error: the ROS arguments were refused: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    node: StmotNode | None = None
    executor = None
    try:
        if stop:
            return 0
        node = StmotNode()
        if heap_reused and node.settings.prefault_mb and not stop:
            seconds = prefault_heap(node.settings.prefault_mb << 20)
            node.get_logger().debug(f"prefaulted {node.settings.prefault_mb} MB of heap in {seconds:.2f} s")
        # everything made at start-up (modules, message classes, the node) lives as long as the process: out of
        # the cyclic collector, whose full passes over it would stall a frame
        gc.collect()
        gc.freeze()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        node.start()
        while not stop and rclpy.ok():
            executor.spin_once()  # returns at least every poll period of the node (its timer)
        if stop:
            node.get_logger().info(f"{stop.signal}: stopping")
    except (ConfigError, LayoutError) as e:
        print(f"stmot_node: error: {e}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            if rclpy.ok():  # a clean stop: publish what the output lag still holds
                node.flush()
            if executor is not None:
                executor.remove_node(node)
                executor.shutdown()
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
