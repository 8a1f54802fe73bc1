"""analysis.bag: bags written with rosbags read back by rosbags and by the mcap library;
damaged bags (no metadata.yaml, truncated MCAP, not a bag) give warnings or one-line errors."""

import shutil

import numpy as np
import pytest

from lwa4_posture_control.analysis.bag import BagWriter, load_run, read_bag, typestore
from lwa4_posture_control.analysis.log_bag import write_log_bag
from lwa4_posture_control.errors import BagError


def test_roundtrip_rosbags(bags, offline_logs, model):
    log = offline_logs["minimize_force"]
    contents = read_bag(bags["minimize_force"])
    assert contents.reader == "rosbags" and contents.warnings == []
    assert contents.topics["/joint_states"].count == len(log["t"])
    run = load_run(bags["minimize_force"], model.joint_names)
    np.testing.assert_array_equal(run.q.values, log["q"])
    np.testing.assert_allclose(run.q.t, log["t"], rtol=0, atol=1e-12)  # k/1000 vs k·0.001
    assert len(run.commands) == len(log["t"]) and all(c[0] is not None for c in run.commands)


def test_mcap_library_reads_it_independently(bags, offline_logs):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    log = offline_logs["minimize_force"]
    mcap_file = next(bags["minimize_force"].glob("*.mcap"))
    positions = []
    with mcap_file.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        for schema, channel, message, decoded in reader.iter_decoded_messages(["/joint_states"]):
            assert schema.name == "sensor_msgs/msg/JointState" and channel.message_encoding == "cdr"
            positions.append(list(decoded.position))
    np.testing.assert_array_equal(np.array(positions), log["q"])


def test_existing_output_is_refused(tmp_path):
    with pytest.raises(BagError, match="exists already"):
        BagWriter(tmp_path)


@pytest.fixture(scope="module")
def flushed_bag(offline_logs, tmp_path_factory):
    """Written with a chunk flush every 0.1 s, as the recorder does."""
    path = tmp_path_factory.mktemp("flushed") / "bag"
    write_log_bag(offline_logs["minimize_force"], path, flush_period=0.1)
    return path


def _damaged_copy(bag, tmp_path, keep_fraction, keep_metadata):
    damaged = tmp_path / "damaged"
    shutil.copytree(bag, damaged)
    if not keep_metadata:
        (damaged / "metadata.yaml").unlink()
    mcap_file = next(damaged.glob("*.mcap"))
    data = mcap_file.read_bytes()
    mcap_file.write_bytes(data[:int(len(data) * keep_fraction)])
    return damaged


@pytest.mark.parametrize("keep_metadata", [False, True])
def test_truncated_bag_is_read_up_to_the_cut(flushed_bag, tmp_path, keep_metadata):
    damaged = _damaged_copy(flushed_bag, tmp_path, 0.6, keep_metadata)
    contents = read_bag(damaged)
    assert contents.reader == "mcap-stream"
    assert any("truncated" in w for w in contents.warnings)
    count = contents.topics["/joint_states"].count
    assert 400 < count < 700   # chunks of 0.1 s: at most one lost beyond the cut


def test_not_a_bag(tmp_path):
    with pytest.raises(BagError, match="no such bag"):
        read_bag(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="not a rosbag2 bag"):
        read_bag(tmp_path / "empty")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not a readable MCAP"):
        read_bag(junk)


def test_undecodable_payload_is_counted_not_fatal(tmp_path):
    store = typestore()
    with BagWriter(tmp_path / "bad", store) as writer:
        conn = writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        writer.write(conn, 1, b"\x00\x01\x00\x00garbage")
    contents = read_bag(tmp_path / "bad")
    assert contents.topics["/joint_states"].undecodable == 1
    assert any("could not be decoded" in w for w in contents.warnings)


def test_trailing_bytes_after_the_last_field_are_tolerated(tmp_path):
    """rclpy/Fast CDR end a JointState with empty velocity/effort 8 bytes beyond its last field
    (the controller's diagnostics); rosbags alone rejects that, the reader does not."""
    store = typestore()
    T = store.types
    msg = T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=2),
                                        frame_id="arm_base_link"),
        name=["objective", "null_space_scale"], position=np.array([0.5, 1.0]),
        velocity=np.empty(0), effort=np.empty(0))
    data = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState")) + b"\x00\x00\x00\x00\xf8\x9a\x55\x47"
    with BagWriter(tmp_path / "padded", store) as writer:
        conn = writer.add_topic("/posture_controller/diagnostics", "sensor_msgs/msg/JointState")
        writer.write(conn, 1, data)
    contents = read_bag(tmp_path / "padded")
    assert contents.warnings == []
    [decoded] = contents.messages("/posture_controller/diagnostics")
    assert list(decoded.name) == ["objective", "null_space_scale"]
    assert decoded.position.tolist() == [0.5, 1.0] and decoded.header.stamp.nanosec == 2


def test_appended_messages_are_the_bytes_rosbags_writes(tmp_path):
    """``mcap_append`` (one struct pack per message) against rosbags' own ``Writer.write``:
    the same messages on three topics, bag times out of order, past rosbags' 1 MiB chunk
    limit and across flushes, give byte-identical .mcap files and the same metadata."""
    from lwa4_posture_control.analysis.bag import BagWriter
    rng = np.random.default_rng(3)
    sizes = rng.integers(8, 3000, 1500)
    times = 10_000 + np.cumsum(rng.integers(-5, 1000, sizes.size))   # some go back
    topics = (("/a", "std_msgs/msg/String"), ("/b", "sensor_msgs/msg/JointState"),
              ("/c", "std_msgs/msg/Float64"))
    files = []
    for way in ("appended", "rosbags"):
        bag = tmp_path / way / "bag"
        bag.parent.mkdir()
        with BagWriter(bag) as writer:
            if way == "rosbags":
                writer._appender = None
            else:
                assert writer._appender is not None   # the fast path is taken here
            connections = [writer.add_topic(t, m) for t, m in topics]
            for k, (size, t) in enumerate(zip(sizes, times)):
                writer.write(connections[k % 3], int(t), rng.bytes(int(size)))
                if k % 400 == 399:
                    writer.flush()
            assert writer.counts == {"/a": 500, "/b": 500, "/c": 500}
        files.append(((bag / "bag.mcap").read_bytes(), (bag / "metadata.yaml").read_text()))
        rng = np.random.default_rng(3)
        sizes = rng.integers(8, 3000, 1500)
        times = 10_000 + np.cumsum(rng.integers(-5, 1000, sizes.size))
    assert len(files[0][0]) > 2 * 2 ** 20    # several chunks
    assert files[0][0] == files[1][0]
    assert files[0][1] == files[1][1]
