"""Keep idle CPUs responsive while a 1 kHz loop runs: a Linux PM QoS request on
``/dev/cpu_dma_latency``, the standard real-time practice (cyclictest does the same).

Why: between two cycles the loop processes sleep about half a period. An idle CPU enters an
idle state (``haltpoll``/C-states; in a VM a halt exits to the hypervisor), and the first
microseconds after the wake-up run slowly, so a callback that follows a sleep takes several
times as long as one that runs back to back; with a latency request held the idle CPUs poll
instead of halting, and the callback after a sleep runs nearly as fast again
(``benchmarks/README.md`` tells how to measure it). The request is system-wide and lasts while
the file stays open (until the process exits or ``close()``); polling costs power, not
throughput.

Writing the device needs root (or a udev rule giving the user write access). Without it the
request is skipped and the node logs one info line saying so; nothing else changes. The
parameter (``cpu_dma_latency``) is checked by the node's schema.
"""

from __future__ import annotations

import os
import struct

DEVICE = "/dev/cpu_dma_latency"
OFF = -1   # the parameter value that leaves the system's setting alone


class CpuLatencyRequest:
    """Hold a PM QoS CPU wake-up latency of ``microseconds`` (``OFF``: do nothing).

    ``active`` says whether the request is held; ``reason`` why not (empty when held or off).
    """

    def __init__(self, microseconds: int, device: str = DEVICE):
        self.microseconds, self.device = int(microseconds), device
        self.active, self.reason = False, ""
        self._fd = None
        if self.microseconds == OFF:
            return
        if self.microseconds < 0:
            raise ValueError(f"cpu_dma_latency must be >= 0 µs or {OFF} (off), got {microseconds}")
        try:
            self._fd = os.open(device, os.O_WRONLY)
            os.write(self._fd, struct.pack("i", self.microseconds))
        except OSError as exc:
            self.close()
            self.reason = f"{device}: {exc.strerror or exc}"
            return
        self.active = True

    def describe(self) -> str:
        """One line for the node's start-up log."""
        if self.microseconds == OFF:
            return "CPU wake-up latency: system setting (cpu_dma_latency -1)"
        if self.active:
            return (f"CPU wake-up latency held at {self.microseconds} µs ({self.device}) while "
                    "this node runs")
        return (f"CPU wake-up latency not set ({self.reason}): idle CPUs may make cycles "
                "late; run as root or allow writing the device (README), or set "
                "cpu_dma_latency -1 to silence this")

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        self.active = False


def hold(node, microseconds: int) -> CpuLatencyRequest:
    """Request ``microseconds`` and report it in one info line (last step of a node's start)."""
    request = CpuLatencyRequest(microseconds)
    node.get_logger().info(request.describe())
    return request
