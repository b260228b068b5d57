"""``ccc-plan`` against hostile input (issue 14, items 2 and 3): a bad batch line is refused alone and never
stops the run or changes another line; loose JSON types, out-of-range numbers and bad command-line numbers
are ``invalid_input``; batch output streams; ``| head -1``, Ctrl-C and invalid UTF-8 end quietly."""

from __future__ import annotations

import io
import json
import math
import os
import select
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_cli import EX1, EX1_A, ORIGIN, check_path_json, strict_loads

from ccc_planner import cli

REPO = Path(__file__).resolve().parent.parent
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])}
GOOD = {"id": "good", "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0], "length": 7}
GOOD_REACH = {"id": "good", "start": [-3, 1, math.pi / 4], "goal": [0, 0, 0]}


def batch(command: str, lines: list, binary: bool = False) -> tuple[int, list[dict]]:
    """Run ``ccc-plan COMMAND --batch`` in this process on ``lines`` (dicts as JSON, str / bytes as is)."""
    raw = b"".join((x if isinstance(x, bytes) else (x if isinstance(x, str) else json.dumps(x)).encode()) + b"\n"
                   for x in lines)
    out = io.StringIO()
    code = cli.main([command, "--batch"], stdin=io.BytesIO(raw) if binary else io.StringIO(raw.decode()), stdout=out)
    return code, [strict_loads(line) for line in out.getvalue().splitlines()]


def check_good(result: dict) -> None:
    assert result["id"] == "good" and result["ok"] is True, result
    check_path_json({k: v for k, v in result.items() if k != "id"}, EX1_A, ORIGIN, 7.0)


def assert_refused_alone(command: str, bad, field: str | None = None) -> dict:
    """``bad`` between two good lines: exactly one invalid_input line for it (naming ``field``), the good
    lines answered as when alone."""
    good = GOOD if command == "path" else GOOD_REACH
    _, alone = batch(command, [good], binary=True)
    code, results = batch(command, [good, bad, good], binary=True)
    assert code == cli.EXIT_OK and len(results) == 3
    assert results[0] == results[2] == alone[0] and results[0]["ok"] is True
    if command == "path":
        check_good(results[0])
    refused = results[1]
    assert refused["ok"] is False and refused["error"] == "invalid_input", refused
    if field is not None:
        assert f"invalid {field} = " in refused["message"], refused["message"]
    return refused


# ---------------------------------------------------------------------------------------------
# Item 2: one line never stops or poisons a batch


@pytest.mark.parametrize("command", ["path", "reach"])
def test_deeply_nested_line_is_refused_alone(command):
    """Was: RecursionError, every line of path --batch lost, reach --batch stopped mid-output."""
    deep = '{"id": 2, "x": ' + "[" * 1000 + "]" * 1000 + "}"
    refused = assert_refused_alone(command, deep, "line 2")
    assert "nested 1001 deep" in refused["message"] and f"at most {cli.MAX_JSON_DEPTH}" in refused["message"]
    assert len(refused["message"]) < 200  # the 2 KB line is not copied into the message


def test_nesting_up_to_the_limit_is_read_and_the_id_echoed():
    ident = 0
    for _ in range(cli.MAX_JSON_DEPTH - 1):  # the request object is one level
        ident = [ident]
    code, results = batch("reach", [{**GOOD_REACH, "id": ident}, {**GOOD_REACH, "id": [ident]}])
    assert results[0]["ok"] is True and results[0]["id"] == ident
    assert results[1]["ok"] is False and f"nested {cli.MAX_JSON_DEPTH + 1} deep" in results[1]["message"]


def test_nesting_inside_strings_does_not_count():
    code, results = batch("reach", [{**GOOD_REACH, "id": "[" * 5000 + '\\"{' * 100}])
    assert results[0]["ok"] is True and results[0]["id"] == "[" * 5000 + '\\"{' * 100


@pytest.mark.parametrize("command", ["path", "reach"])
def test_integer_beyond_the_float_range_is_refused_alone(command):
    """Was: every line of path --batch failed with planning_failure: OverflowError."""
    big = int("1" + "0" * 400)
    field = "length" if command == "path" else "r_min"
    refused = assert_refused_alone(command, {**(GOOD if command == "path" else GOOD_REACH), field: big}, field)
    assert "beyond the float range" in refused["message"] and "(401 characters)" in refused["message"]


def test_integer_beyond_pythons_digit_limit_is_refused_alone():
    """Was: ValueError (Exceeds the limit (4300 digits)) out of json.loads."""
    line = json.dumps(GOOD)[:-1] + ', "r_min": 1' + "0" * 5000 + "}"
    refused = assert_refused_alone("path", line, "line 2")
    assert "unusable JSON" in refused["message"]


def test_a_planner_bug_on_one_request_fails_that_line_only(monkeypatch):
    """Should plan_batch itself raise (a core bug), only the culprit line fails, as planning_failure."""
    real = cli.plan_batch

    def buggy(requests, workers=1):
        if any(r["length"] == 13.0 for r in requests):
            raise OverflowError("cannot convert float infinity to integer")
        return real(requests, workers=workers)

    _, alone = batch("path", [GOOD])
    monkeypatch.setattr(cli, "plan_batch", buggy)
    code, results = batch("path", [GOOD, {**GOOD, "id": 2, "length": 13}, GOOD])
    assert code == 0 and results[0] == results[2] == alone[0]
    assert results[1]["id"] == 2 and results[1]["error"] == "planning_failure"
    assert "OverflowError: cannot convert float infinity to integer" in results[1]["message"]


def test_single_request_planner_bug_is_one_json_object(monkeypatch):
    """Was: ``--r-min 1e-300`` gave an OverflowError traceback (scalar._round_key), exit 1."""
    def buggy(*args, **kwargs):
        raise OverflowError("cannot convert float infinity to integer")

    monkeypatch.setattr(cli, "plan", buggy)
    out = io.StringIO()
    assert cli.main(["path", *EX1, "--length", "7"], stdout=out) == cli.EXIT_FAILURE
    (line,) = out.getvalue().splitlines()
    assert strict_loads(line) == {"ok": False, "error": "planning_failure",
                                  "message": "OverflowError: cannot convert float infinity to integer"}


def test_tiny_r_min_is_one_json_object_without_traceback():
    proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", "--start", "0", "0", "0", "--goal", "1",
                           "0", "0", "--length", "2", "--r-min", "1e-300"], capture_output=True, text=True, env=ENV,
                          timeout=60, check=False)
    (line,) = proc.stdout.splitlines()
    result = strict_loads(line)
    assert proc.stderr == "" and result["ok"] is False
    assert proc.returncode == {"invalid_input": 2, "unreachable": 3, "planning_failure": 4}[result["error"]]


# ---------------------------------------------------------------------------------------------
# Item 3: loose types, NaN / Infinity, wrong shapes, unknown fields


@pytest.mark.parametrize(("change", "field"), [
    ({"length": "20"}, "length"), ({"length": True}, "length"), ({"length": None}, "length"),
    ({"length": [7]}, "length"), ({"length": {"m": 7}}, "length"),
    ({"start": "000"}, "start"), ({"start": [0, 0]}, "start"), ({"start": [0, 0, 0, 0]}, "start"),
    ({"goal": {"x": 0, "y": 0, "th": 0}}, "goal"), ({"start": [0, "1", 0]}, "start[1]"),
    ({"goal": [0, 0, True]}, "goal[2]"), ({"r_min": "1"}, "r_min"), ({"r_min": False}, "r_min"),
    ({"objective": 3}, "objective"), ({"objective": "fastest"}, "objective"),
    ({"rmin": 2}, "request"), ({"lenght": 7}, "request"),
])
def test_loose_types_and_unknown_fields_are_refused(change, field):
    """Was: "20" read as 20.0, "000" as (0, 0, 0), true as 1.0, a misspelt r_min silently defaulted."""
    assert_refused_alone("path", {**GOOD, **change}, field)


@pytest.mark.parametrize(("literal", "field", "shown"), [
    ("NaN", "length", "NaN"), ("Infinity", "length", "Infinity"), ("-Infinity", "r_min", "-Infinity"),
    ("1e400", "length", "1e400"), ("-1e309", "r_min", "-1e309"),
])
def test_non_finite_json_numbers_are_refused_with_their_text(literal, field, shown):
    line = json.dumps({k: v for k, v in GOOD.items() if k != field})[:-1] + f', "{field}": {literal}}}'
    refused = assert_refused_alone("path", line, field)
    assert f"invalid {field} = {shown}: must be a finite number" in refused["message"]


def test_reach_lines_are_checked_the_same_way():
    assert_refused_alone("reach", {**GOOD_REACH, "start": "000"}, "start")
    assert_refused_alone("reach", {**GOOD_REACH, "goal": [0, 0, None]}, "goal[2]")
    assert_refused_alone("reach", {**GOOD_REACH, "length": 7}, "request")  # reach has no length


def test_numbers_that_are_fine():
    """Integers, exponents and -0 (read as 0: the desired length prints as 0.0, not -0.0)."""
    code, results = batch("path", [{"id": 1, "start": [1, 2, 3], "goal": [1, 2, 3], "length": -0.0},
                                   '{"id": 2, "start": [-3, 1, 0.7853981633974483], "goal": [0, 0, 0], '
                                   '"length": 7E0, "r_min": 1}'])
    assert [r["ok"] for r in results] == [True, True]
    assert math.copysign(1.0, results[0]["desired_length"]) == 1.0 and results[0]["segments"] == []
    check_path_json({k: v for k, v in results[1].items() if k != "id"}, EX1_A, ORIGIN, 7.0)


# ---------------------------------------------------------------------------------------------
# Bytes: invalid UTF-8, over-long lines, byte-order mark


def test_invalid_utf8_line_is_refused_alone():
    refused = assert_refused_alone("path", b'\xff\xfe{"id": 2}', "line 2")
    assert "not UTF-8 (byte 0)" in refused["message"]
    assert_refused_alone("path", json.dumps({**GOOD, "id": "caf\xe9"}, ensure_ascii=False).encode("latin-1"), "line 2")


def test_lone_surrogate_from_a_text_stream_is_refused_alone():
    text = "\n".join([json.dumps(GOOD), '{"id": "\udcff"}', json.dumps(GOOD)])  # as read with surrogateescape
    out = io.StringIO()
    assert cli.main(["path", "--batch"], stdin=io.StringIO(text), stdout=out) == 0
    results = [strict_loads(line) for line in out.getvalue().splitlines()]
    assert [r["ok"] for r in results] == [True, False, True] and "not UTF-8" in results[1]["message"]


def test_invalid_utf8_on_a_strict_stdin_loses_nothing():
    """Was: UnicodeDecodeError out of sys.stdin (PYTHONIOENCODING=utf-8:strict), the whole batch lost."""
    raw = b"\n".join([json.dumps(GOOD).encode(), b"\xff\xfe\x00junk", json.dumps(GOOD).encode()]) + b"\n"
    proc = subprocess.run([sys.executable, "-m", "ccc_planner.cli", "path", "--batch"], input=raw,
                          capture_output=True, env={**ENV, "PYTHONIOENCODING": "utf-8:strict"}, timeout=60,
                          check=False)
    assert proc.returncode == 0 and proc.stderr == b""
    results = [strict_loads(line) for line in proc.stdout.decode().splitlines()]
    assert [r["ok"] for r in results] == [True, False, True] and results[1]["error"] == "invalid_input"


def test_over_long_line_is_refused_alone():
    """A line one byte over MAX_LINE_BYTES (1 MiB), and another without any newline at the end."""
    long_line = b'{"id": "' + b"x" * (cli.MAX_LINE_BYTES - 9) + b'"}'
    assert len(long_line) == cli.MAX_LINE_BYTES + 1
    refused = assert_refused_alone("path", long_line, "line 2")
    assert f"<{cli.MAX_LINE_BYTES + 1} bytes>" in refused["message"] and "longer than" in refused["message"]
    fits = b'{"id": "' + b"x" * (cli.MAX_LINE_BYTES - 10) + b'"}'
    code, results = batch("reach", [fits], binary=True)
    assert results[0]["error"] == "invalid_input" and "missing field(s) start, goal" in results[0]["message"]
    out = io.StringIO()
    cli.main(["path", "--batch"], stdin=io.BytesIO(json.dumps(GOOD).encode() + b"\n" + b"[" * (3 << 20)), stdout=out)
    first, last = (strict_loads(line) for line in out.getvalue().splitlines())
    check_good(first)
    assert last["error"] == "invalid_input" and f"<{3 << 20} bytes>" in last["message"]


def test_byte_order_mark_crlf_and_blank_lines():
    raw = b"\xef\xbb\xbf" + json.dumps(GOOD).encode() + b"\r\n\r\n   \n" + json.dumps(GOOD).encode() + b"\r\n"
    out = io.StringIO()
    assert cli.main(["path", "--batch"], stdin=io.BytesIO(raw), stdout=out) == 0
    results = [strict_loads(line) for line in out.getvalue().splitlines()]
    assert len(results) == 2
    for result in results:
        check_good(result)


# ---------------------------------------------------------------------------------------------
# Any hostile line (hypothesis): refused alone, the rest unchanged

JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
                           lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner,
                                                                                       max_size=4), max_leaves=12)
HOSTILE = st.one_of(
    st.binary(max_size=40),
    st.text(max_size=40).map(lambda t: t.encode("utf-8", "surrogatepass")),
    JSON_VALUES.map(lambda v: json.dumps(v).encode()),
    st.tuples(st.sampled_from(["start", "goal", "length", "r_min", "objective", "id", "extra"]), JSON_VALUES).map(
        lambda kv: json.dumps({**GOOD, "id": "hostile", kv[0]: kv[1]}).encode()),
    st.integers(1, 2000).map(lambda n: b"[" * n + b"]" * n),
)


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(HOSTILE, min_size=1, max_size=4))
def test_hostile_lines_never_change_the_others(hostile):
    lines = [line.replace(b"\n", b" ") for line in hostile]
    code, results = batch("path", [GOOD, *lines, GOOD], binary=True)
    shown = [line for line in lines if line.strip()]
    assert code == 0 and len(results) == len(shown) + 2
    check_good(results[0])
    assert results[-1] == results[0]
    for line, result in zip(shown, results[1:-1]):
        if result["ok"]:  # a hostile line that happens to be a valid request: its path must be valid too
            request = json.loads(line)
            check_path_json({k: v for k, v in result.items() if k != "id"}, request["start"], request["goal"],
                            request["length"], request.get("r_min", 1.0))
        else:
            assert result["error"] in ("invalid_input", "unreachable") and result["message"]


# ---------------------------------------------------------------------------------------------
# Command-line numbers


@pytest.mark.parametrize("text", ["1e400", "-1e400", "nan", "NaN", "inf", "-infinity", "0x10", "1_000", "",
                                  "abc", "1e", "1,5", "७", "-inf", "-nan", "-1_0", "-.", "- 1"])
@pytest.mark.parametrize("flag", ["--length", "--r-min", "--speed", "--arrival-time", "--start"])
def test_bad_command_line_numbers_are_invalid_input(flag, text):
    """Was: 1_000 read as 1000, 1e400 reported as inf, 0x10 an argparse usage error."""
    if flag == "--start":
        argv = ["path", "--start", "0", text, "0", "--goal", "5", "0", "0", "--length", "7"]
    elif flag in ("--speed", "--arrival-time"):
        argv = ["path", *EX1, "--speed", "2", "--arrival-time", "3", flag, text]
    else:
        argv = ["path", *EX1, "--length", "7", flag, text]
    out = io.StringIO()
    assert cli.main(argv, stdout=out) == cli.EXIT_INVALID
    (line,) = out.getvalue().splitlines()
    result = strict_loads(line)
    name = {"--length": "length", "--r-min": "r_min", "--speed": "speed", "--arrival-time": "arrival_time",
            "--start": "--start Y"}[flag]
    assert result["error"] == "invalid_input" and f"invalid {name} = " in result["message"], result


def test_command_line_numbers_that_are_fine():
    """-0 is 0; exponent notation also for negative pose components (argparse took -1e-3 for an option)."""
    out = io.StringIO()
    assert cli.main(["path", "--start", "1", "2", "3", "--goal", "1", "2", "3", "--length", "-0"], stdout=out) == 0
    assert math.copysign(1.0, json.loads(out.getvalue())["desired_length"]) == 1.0
    out = io.StringIO()
    assert cli.main(["path", "--start", "-3E0", "1", "7.853981633974483e-1", "--goal", "-0", "0", "-0.0e-3",
                     "--length", "+7", "--r-min", " 1.0 "], stdout=out) == 0
    check_path_json(json.loads(out.getvalue()), EX1_A, ORIGIN, 7.0)


def test_speed_times_arrival_time_beyond_the_float_range():
    out = io.StringIO()
    assert cli.main(["path", *EX1, "--speed", "1e200", "--arrival-time", "1e200"], stdout=out) == cli.EXIT_INVALID
    assert "invalid arrival_time = 1e+200: speed x arrival time is beyond the float range" in out.getvalue()


def test_unwritable_plot_is_a_clear_error(tmp_path, capsys):
    out = io.StringIO()
    (tmp_path / "a-file").write_text("")
    target = str(tmp_path / "a-file" / "x.png")  # its folder cannot be made
    assert cli.main(["path", *EX1, "--length", "7", "--plot", target], stdout=out) == cli.EXIT_INVALID
    check_good({**json.loads(out.getvalue()), "id": "good"})
    assert f"ccc-plan: error: --plot {target}:" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------
# Streaming, broken pipes, Ctrl-C (subprocesses with pipes, every wait bounded)


def read_line(stream, timeout: float) -> bytes:
    """One line from a pipe, or b"" if none arrived within ``timeout`` seconds."""
    fd, data, deadline = stream.fileno(), b"", time.monotonic() + timeout
    while not data.endswith(b"\n"):
        if not select.select([fd], [], [], max(0.0, deadline - time.monotonic()))[0]:
            return b""
        byte = os.read(fd, 1)
        if not byte:
            return data
        data += byte
    return data


def start_cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "ccc_planner.cli", *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=ENV, **kwargs)


def feed_forever(proc: subprocess.Popen, line: bytes, stop: threading.Event, block_lines: int = 2000,
                 pause: float = 0.0) -> threading.Thread:
    """Write ``line`` to ``proc`` in blocks of ``block_lines``, ``pause`` seconds apart, until it exits or
    ``stop`` is set (pauses make the CLI answer in small chunks)."""
    def run():
        block = line * block_lines
        try:
            while not stop.is_set() and proc.poll() is None:
                proc.stdin.write(block)
                proc.stdin.flush()
                time.sleep(pause)
        except (BrokenPipeError, ValueError, OSError):
            pass

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_each_answer_arrives_before_the_input_is_closed():
    """Was: nothing printed until the end of the input (300 000 lines: 40 s to the first line, 1 GB)."""
    proc = start_cli("path", "--batch")
    try:
        for ident in ("a", "b"):
            proc.stdin.write(json.dumps({**GOOD, "id": ident}).encode() + b"\n")
            proc.stdin.flush()
            result = strict_loads(read_line(proc.stdout, timeout=30).decode())
            assert result["id"] == ident
            check_good({**result, "id": "good"})
        proc.stdin.close()
        assert proc.wait(timeout=30) == 0 and proc.stdout.read() == b""
    finally:
        proc.kill()
        proc.wait()


def test_chunks_are_printed_before_reading_on():
    """In this process: the first results are written while most of the input is still unread."""
    lines = [json.dumps({**GOOD_REACH, "id": i}).encode() + b"\n" for i in range(40)]

    class Source(io.RawIOBase):
        position = 0

        def readable(self):
            return True

        def readinto(self, buffer):
            if self.position >= len(lines):
                return 0
            buffer[:len(lines[self.position])] = lines[self.position]  # one line per read
            self.position += 1
            return len(lines[self.position - 1])

    source, read_at_first_write = Source(), []

    class Sink(io.StringIO):
        def write(self, text):
            read_at_first_write.append(source.position)
            return super().write(text)

    sink = Sink()
    assert cli.run_batch(source, sink, cli.answer_reach_chunk, chunk_lines=10) == 0
    assert [r["id"] for r in map(json.loads, sink.getvalue().splitlines())] == list(range(40))
    assert read_at_first_write[0] == 10 and len(read_at_first_write) == 4


def test_closed_stdout_exits_141_quietly():
    """``| head -1``: was a BrokenPipeError traceback, exit 1."""
    proc = start_cli("reach", "--batch")
    stop = threading.Event()
    feed_forever(proc, json.dumps(GOOD_REACH).encode() + b"\n", stop, block_lines=20, pause=0.01)
    try:
        assert strict_loads(read_line(proc.stdout, timeout=30).decode())["ok"] is True
        proc.stdout.close()
        assert proc.wait(timeout=30) == cli.EXIT_BROKEN_PIPE
        assert proc.stderr.read() == b""
    finally:
        stop.set()
        proc.kill()
        proc.wait()


def test_broken_pipe_in_process_returns_141():
    class Closed(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    assert cli.main(["reach", *EX1], stdout=Closed()) == cli.EXIT_BROKEN_PIPE
    assert cli.main(["reach", "--batch"], stdin=io.StringIO(json.dumps(GOOD_REACH)), stdout=Closed()) == 141


@pytest.mark.parametrize("workers", ["1", "2"])
def test_ctrl_c_exits_130_quietly_with_whole_lines(workers):
    """Ctrl-C (SIGINT to the process group) mid-batch: was a KeyboardInterrupt traceback (and, with workers,
    one per worker process), exit 1; now exit 130, no traceback, every printed line whole."""
    proc = start_cli("path", "--batch", "--workers", workers, start_new_session=True)
    stop = threading.Event()
    if workers == "1":  # small chunks
        feed_forever(proc, json.dumps(GOOD).encode() + b"\n", stop, block_lines=20, pause=0.01)
    else:  # the input never pauses: chunks of 4 096 lines, searched in the worker processes
        feed_forever(proc, json.dumps(GOOD).encode() + b"\n", stop)
    try:
        first = read_line(proc.stdout, timeout=60)
        assert first.endswith(b"\n")
        output: list[bytes] = []
        drain = threading.Thread(target=lambda: output.append(proc.stdout.read()), daemon=True)
        drain.start()  # as a terminal, read on: the chunk being written is finished
        os.killpg(proc.pid, signal.SIGINT)
        assert proc.wait(timeout=60) == cli.EXIT_INTERRUPTED
        stop.set()
        drain.join(timeout=60)
        assert proc.stderr.read() == b""
        lines = (first + b"".join(output)).splitlines()
        assert len(lines) >= 1 and all(strict_loads(line.decode())["ok"] for line in lines)
    finally:
        stop.set()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def test_read_and_write_failures_are_one_line_on_stderr(capsys):
    class Unreadable(io.RawIOBase):
        def readable(self):
            return True

        def readinto(self, buffer):
            raise OSError(5, "Input/output error")

    class Full(io.StringIO):
        def write(self, text):
            raise OSError(28, "No space left on device")

    assert cli.main(["path", "--batch"], stdin=Unreadable(), stdout=io.StringIO()) == cli.EXIT_IO_ERROR
    assert capsys.readouterr().err == "ccc-plan: error: [Errno 5] Input/output error\n"
    assert cli.main(["reach", *EX1], stdout=Full()) == cli.EXIT_IO_ERROR
    assert capsys.readouterr().err == "ccc-plan: error: [Errno 28] No space left on device\n"
