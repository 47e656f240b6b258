"""The "write your own client" example of docs/api.md, run as it is written there
(ctest api.client_example), against a real ankled. It runs in this process, so that conftest's
contract hooks check every response and WebSocket message the example receives too."""
import os
import re
import runpy

from conftest import PASSWORDS

API_MD = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "docs", "api.md")


def example_source():
    with open(API_MD, encoding="utf-8") as f:
        text = f.read()
    section = text.split("\n## Write your own client\n", 1)[1]
    match = re.search(r"```python\n(.*?)\n```", section, re.S)
    assert match, "docs/api.md has no python block under 'Write your own client'"
    return match.group(1) + "\n"


def test_the_example_client_runs_as_written(fresh_server, tmp_path, monkeypatch, capsys):
    script = tmp_path / "client.py"
    script.write_text(example_source())
    monkeypatch.setenv("ANKLED_URL", f"http://127.0.0.1:{fresh_server.port}")
    monkeypatch.setenv("ANKLED_PASSWORD", PASSWORDS["therapist"])
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(script), run_name="__main__")  # a sys.exit() on an error fails the test
    out = capsys.readouterr().out
    assert re.search(r"^session \d+ started$", out, re.M), out
    assert "repetition 0: ROM +" in out and "repetition 1: ROM +" in out, out
    assert "outcome completed: 2 repetitions" in out, out
    assert re.search(r"t=\s*[\d.]+ s  running", out), "no live telemetry was followed"
    csv_files = list(tmp_path.glob("session-*.csv"))
    assert len(csv_files) == 1
    lines = csv_files[0].read_text().splitlines()
    assert lines[0].startswith("t_s,") and len(lines) > 50
    assert f"({len(lines) - 1} samples)" in out
