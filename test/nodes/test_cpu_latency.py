"""nodes/cpu_latency.py without touching the real device: the request is the int32 the PM QoS
interface expects, held while open, skipped with a reason when the device cannot be written."""

import struct

import pytest

from lwa4_posture_control.nodes.cpu_latency import OFF, CpuLatencyRequest


def test_request_writes_the_latency_and_holds_the_file_open(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    request = CpuLatencyRequest(0, device=str(device))
    assert request.active and request.reason == ""
    assert device.read_bytes() == struct.pack("i", 0)
    assert "held at 0 µs" in request.describe()
    request.close()
    assert not request.active
    request.close()   # idempotent


def test_unwritable_device_is_skipped_with_the_reason(tmp_path):
    request = CpuLatencyRequest(0, device=str(tmp_path / "missing" / "cpu_dma_latency"))
    assert not request.active
    assert "No such file" in request.reason and "not set" in request.describe()


def test_off_leaves_the_system_alone_and_negative_values_are_refused(tmp_path):
    device = tmp_path / "cpu_dma_latency"
    request = CpuLatencyRequest(OFF, device=str(device))
    assert not request.active and not device.exists() and "system setting" in request.describe()
    with pytest.raises(ValueError, match="cpu_dma_latency"):
        CpuLatencyRequest(-5, device=str(device))
