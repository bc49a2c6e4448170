"""`botlab serve --mcap FILE`, stopped the normal way (Ctrl-C, SIGTERM), keeps
its recording: a complete MCAP that the mcap reader reads, holding what was
served up to the stop (issue 18, defect 8: it exited 130 with `no partial
output was kept` and no file).

serve runs as a user runs it, in its own process on a pseudo-terminal under
tmp_path; the test is the host, sending TIMESYNC so that the board publishes
(docs/mbot.md).  The check of "up to the stop" is a second count: the number of
messages serve says it wrote, against the number the reader finds.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import pytest
from mcap.reader import make_reader

from botlab.mbot.transport import LinkClosed, open_serial

# the board publishes 7 channels at 220 Hz once a TIMESYNC has come: a few
# hundred messages within the first 0.2 s of sim time, whatever the pace here
ENCODERS_WANTED = 20


@pytest.mark.parametrize("stop, status, word", [(signal.SIGINT, 130, "interrupted"),
                                                (signal.SIGTERM, 143, "terminated")])
def test_a_stopped_serve_keeps_a_readable_recording(tmp_path, stop, status, word):
    link, recording = tmp_path / "mbot", tmp_path / "serve.mcap"
    process = subprocess.Popen([sys.executable, "-m", "botlab.cli", "serve", "--serial-link", str(link),
                                "--mcap", str(recording)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready = process.stderr.readline().strip()
        assert ready == f"serving mbot-105 on {link}", process.communicate(timeout=10)
        host = open_serial(str(link))
        encoders = 0
        deadline = time.monotonic() + 20.0
        try:
            while encoders < ENCODERS_WANTED and time.monotonic() < deadline:
                host.send("MBOT_TIMESYNC", {"utime": int(time.time() * 1e6)})
                encoders += sum(channel == "MBOT_ENCODERS" for channel, _ in host.receive(0.01))
        except LinkClosed:
            pass
        assert encoders >= ENCODERS_WANTED
        process.send_signal(stop)
        _, err = process.communicate(timeout=30)
        host.close()
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == status, err
    assert "Traceback" not in err
    wrote = re.search(rf"wrote {re.escape(str(recording))} \((\d+) messages, (\d+) rows", err)
    assert wrote, err
    assert f"botlab: {word}; {recording} finished at the stop and kept" in err
    with open(recording, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()   # the summary section is there: the file was closed properly
        topics = [channel.topic for _, channel, _ in reader.iter_messages()]
    assert summary is not None and summary.statistics.message_count == int(wrote.group(1)) == len(topics)
    # every pass that published is a row: the host saw ENCODERS_WANTED of them before the stop
    assert topics.count("/pose/odometry") == int(wrote.group(2)) >= ENCODERS_WANTED
    assert sorted(p.name for p in tmp_path.iterdir()) == ["serve.mcap"]  # link gone, no temporary left
