"""Every ``ssti-plan`` sub-command fed hostile arguments (issue 14, points 5 and 6).

Each case asserts the documented exit code (docs/cli.md), no traceback on stderr, a message
on stderr, and with ``--json`` exactly one JSON document on stdout with an ``error`` object
whose ``code`` is the exit code (and ``field`` / ``file`` where the case names them).

Cases run in-process through ``ssti_plan.cli.main``, except the ones that a regression
would turn into an endless read (``/dev/zero``, a FIFO, a 100 GiB sparse file): those run
in one child process with a memory and a time limit, so a regression fails instead of
hanging the suite or filling the machine's memory.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import pytest

from ssti_plan.cli import main

# ------------------------------------------------------------------------------ the files


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """Placeholders of the case table -> paths of hostile (and a few good) files."""
    d = tmp_path_factory.mktemp("hostile")
    os.mkfifo(d / "fifo")
    (d / "dir").mkdir()
    (d / "binary").write_bytes(bytes(range(256)) * 64)  # not UTF-8, has NUL bytes
    (d / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    with open(d / "huge", "wb") as fh:  # sparse: 100 GiB that take no space
        fh.truncate(100 * 2**30)
    (d / "plain").write_text("a regular file\n", encoding="utf-8")
    scenario = "name: x\nmap: {map}\nmission: {mission}\n{extra}"
    for name, args in {
        "mdf_map": dict(map="darpa_sample_mdf", mission="darpa_sample_mdf", extra=""),
        "rndf_mission": dict(map="darpa_sample", mission="darpa_sample", extra=""),
        "zero_map": dict(map="/dev/zero", mission="darpa_sample_mdf", extra=""),
        "nan_pose": dict(map="darpa_sample", mission="darpa_sample_mdf",
                         extra="start: {x_m: .nan, y_m: 0.0, yaw_rad: 0.0}\n"),
        "inf_obstacle": dict(map="darpa_sample", mission="darpa_sample_mdf",
                             extra="traffic:\n  - {kind: static, id: a, x_m: .inf, y_m: 0}\n"),
    }.items():
        (d / f"{name}.yaml").write_text(scenario.format(**args), encoding="utf-8")
    paths = {p.stem: str(p) for p in d.iterdir()}
    paths.update(zero="/dev/zero", missing=str(d / "missing.rndf"),
                 under_file=str(d / "plain" / "sub" / "out.png"),
                 under_file_dir=str(d / "plain" / "sub"), tmp=str(d))
    return paths


# ------------------------------------------------------------------------------ the table


@dataclass(frozen=True)
class Case:
    argv: str  # words split on spaces; {name} placeholders are files above
    code: int = 2
    field: str | None = None  # the error object's "field" when the case names one
    file: str | None = None  # placeholder of the error object's "file"
    type: str | None = None
    json: bool = True  # the sub-command has --json
    hazardous: bool = False  # an unchecked read of this never ends: run in the child
    extra: tuple[str, ...] = ()  # words with spaces, appended as they are

    def words(self, files: dict[str, str]) -> list[str]:
        words = [w.format(**files) for w in self.argv.split()] + list(self.extra)
        return words + (["--json"] if self.json else [])

    @property
    def id(self) -> str:
        return " ".join([self.argv, *self.extra])


H = dict(hazardous=True)
LC = "maneuver lane-change --direction left"
TURN = "maneuver turnaround --road-width-m 7 --lanes-each-way 1"
ROUTE = "route darpa_sample --from 1.1.1 --to 1.2.6"

CASES = [
    # map info / check / plot / export: input files
    Case("map info {zero}", file="zero", field="FILE", type="bad_file", **H),
    Case("map info {fifo}", file="fifo", field="FILE", type="bad_file", **H),
    Case("map info {huge}", file="huge", field="FILE", type="bad_file", **H),
    Case("map info {dir}", file="dir", field="FILE", type="bad_file"),
    Case("map info {binary}", file="binary", type="parse_error"),
    Case("map info {missing}", file="missing", type="bad_file"),
    Case("map info darpa_sample {zero}", **H),  # a list: the failed entry has the error
    Case("map check {zero} darpa_sample_mdf", file="zero", field="RNDF", **H),
    Case("map check darpa_sample {fifo}", file="fifo", field="MDF", **H),
    Case("map check darpa_sample_mdf darpa_sample", field="RNDF", type="bad_file"),
    Case("map plot {huge} -o {tmp}/m.png", file="huge", **H),
    Case("map plot {dir} -o {tmp}/m.png", file="dir"),
    Case("map plot darpa_sample_mdf -o {tmp}/m.png", type="bad_file"),
    Case("map plot darpa_sample -o {tmp}/m.xyz", field="--output", type="bad_output"),
    Case("map plot darpa_sample -o {tmp}/noending", field="--output", type="bad_output"),
    Case("map plot darpa_sample -o {dir}", field="--output", type="bad_output"),
    Case("map plot darpa_sample -o {under_file}", field="--output", type="bad_output"),
    Case("map plot darpa_sample -o /proc/no.png", field="--output", type="bad_output"),
    Case("map plot darpa_sample -o {tmp}/m.png --lane-width-m nan", field="--lane-width-m",
         type="usage"),
    Case("map plot darpa_sample -o {tmp}/m.png --lane-width-m 1e308", field="--lane-width-m"),
    Case("map plot darpa_sample -o {tmp}/m.png --lane-width-m 0", field="--lane-width-m"),
    Case("map export {zero} -o {tmp}/m.geojson", file="zero", **H),
    Case("map export darpa_sample -o {dir}", field="--output", type="bad_output"),
    Case("map export darpa_sample -o {under_file}", field="--output", type="bad_output"),
    Case("map export darpa_sample -o {tmp}/m.geojson --lane-width-m inf", field="--lane-width-m"),
    Case("map export darpa_sample -o {tmp}/m.geojson --frame mars", field="--frame"),
    # route
    Case("route {zero} --to 1.2.6", file="zero", field="RNDF", **H),
    Case("route darpa_sample {fifo}", file="fifo", field="MDF", **H),
    Case("route darpa_sample_mdf --to 1.2.6", field="RNDF", type="bad_file"),
    Case("route darpa_sample darpa_sample", field="MDF", type="bad_file"),
    Case(ROUTE + " --config {binary}", file="binary", field="--config", type="bad_file"),
    Case(ROUTE + " --config {latin1}", file="latin1", type="bad_file"),
    Case(ROUTE + " --config {dir}", file="dir", field="--config"),
    Case(ROUTE + " --config {huge}", file="huge", field="--config", **H),
    Case("route darpa_sample --to 1.2.6 --from-pose nan,0,0", field="--from-pose"),
    Case("route darpa_sample --to 1.2.6 --from-pose 0,inf,0", field="--from-pose"),
    Case("route darpa_sample --to 1.2.6 --from-pose 1e308,0,0", field="--from-pose"),
    Case("route darpa_sample --to 1.2.6 --from-pose 0,0,-nan", field="--from-pose"),
    Case("route darpa_sample --to 1.2.6 --from-pose 1,2", field="--from-pose"),
    Case(ROUTE + " --plot {tmp}/r.txt", field="--plot", type="bad_output"),
    Case(ROUTE + " --plot {dir}", field="--plot", type="bad_output"),
    Case(ROUTE + " --plot {under_file}", field="--plot", type="bad_output"),
    Case(ROUTE + " --exclude 1.2", field="--exclude"),
    Case("route darpa_sample --from 1.1.1 --to 1.2.6 --exclude 1.2.5-1.2.6", code=3,
         type="no_route"),
    # maneuver turnaround / lane-change: numbers and the plot
    Case(TURN + " --min-turn-radius-m 1e308", field="--min-turn-radius-m", type="usage"),
    Case(TURN + " --min-turn-radius-m nan", field="--min-turn-radius-m"),
    Case(TURN + " --min-turn-radius-m -6", field="--min-turn-radius-m"),
    Case("maneuver turnaround --road-width-m inf --lanes-each-way 1 --min-turn-radius-m 6",
         field="--road-width-m"),
    Case("maneuver turnaround --road-width-m 7 --lanes-each-way 0 --min-turn-radius-m 6",
         field="--lanes-each-way"),
    Case("maneuver turnaround --road-width-m 7 --lanes-each-way 1000000000 --min-turn-radius-m 6",
         field="--lanes-each-way"),
    Case("maneuver turnaround --road-width-m 7 --lanes-each-way 1.5 --min-turn-radius-m 6",
         field="--lanes-each-way"),
    Case("maneuver turnaround --road-width-m 7 --lanes-each-way 1" + "0" * 400 + " --min-turn-radius-m 6",
         field="--lanes-each-way"),  # an integer too large for a float
    Case(TURN + " --min-turn-radius-m 6 --vehicle-length-m nan", field="--vehicle-length-m"),
    Case(TURN + " --min-turn-radius-m 6 --wheelbase-m 1e308", field="--wheelbase-m"),
    Case(TURN + " --min-turn-radius-m 6 --space-ahead-m 0", field="--space-ahead-m"),
    Case(TURN + " --min-turn-radius-m 6 --space-behind-m -1", field="--space-behind-m"),
    Case(TURN + " --min-turn-radius-m 6 --wheelbase-m 9", type="bad_value"),  # longer than the car
    Case(TURN + " --min-turn-radius-m 6 --plot {tmp}/t.xyz", field="--plot", type="bad_output"),
    Case(TURN + " --min-turn-radius-m 6 --plot {dir}", field="--plot", type="bad_output"),
    Case(LC + " --speed-mps 10 --lane-width-m inf", field="--lane-width-m"),
    Case(LC + " --speed-mps nan --lane-width-m 3.5", field="--speed-mps"),
    Case(LC + " --speed-mps 0 --lane-width-m 3.5", field="--speed-mps"),
    Case(LC + " --speed-mps 1e308 --lane-width-m 3.5", field="--speed-mps"),
    Case(LC + " --speed-mps 40 --lane-width-m 3.5", field="--speed-mps", type="bad_value"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --obstacle-s-m nan", field="--obstacle-s-m"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --obstacle-s-m 0", field="--obstacle-s-m"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --obstacle-s-m -5", field="--obstacle-s-m"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --obstacle-s-m 1e308", field="--obstacle-s-m"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --max-speed-mps inf", field="--max-speed-mps"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --plot {under_file}", field="--plot"),
    Case(LC + " --speed-mps 10 --lane-width-m 3.5 --direction up", field="--direction",
         type="usage"),
    # config show / check
    Case("config show --config {zero}", file="zero", field="--config", **H),
    Case("config show --config {fifo}", file="fifo", field="--config", **H),
    Case("config show --config {binary}", file="binary", type="bad_file"),
    Case("config show --config {dir}", file="dir", type="bad_file"),
    Case("config show --set vehicle.length_m=nan", field="vehicle.length_m",
         type="config_error"),
    Case("config show --set vehicle.length_m=1e308", field="vehicle.length_m"),
    Case("config check {zero}", file="zero", field="FILE", **H),
    Case("config check {huge}", file="huge", **H),
    Case("config check {binary}", file="binary", type="bad_file"),
    Case("config check {latin1}", file="latin1", type="bad_file"),
    Case("config check {dir}", file="dir", type="bad_file"),
    Case("config check {missing}", file="missing", type="bad_file"),
    # run: scenario files, their maps, --config, --out
    Case("commonroad solve {zero} -o {tmp}/s.xml", file="zero", field="FILE", **H),
    Case("commonroad solve {fifo} -o {tmp}/s.xml", file="fifo", field="FILE", **H),
    Case("commonroad solve {huge} -o {tmp}/s.xml", file="huge", field="FILE", **H),
    Case("commonroad solve {missing} -o {tmp}/s.xml", file="missing", field="FILE",
         type="bad_file"),
    Case("commonroad solve {dir} -o {tmp}/s.xml", file="dir", field="FILE", type="bad_file"),
    Case("commonroad solve {plain} -o {dir}", field="--output", type="bad_output"),
    Case("commonroad export {missing} -o {tmp}/s.xml", file="missing", type="bad_file"),
    Case("commonroad export default -o {dir}", field="--output", type="bad_output"),
    Case("run {zero}", file="zero", field="SCENARIO", **H),
    Case("run {fifo}", file="fifo", field="SCENARIO", **H),
    Case("run {huge}", file="huge", **H),
    Case("run {binary}", file="binary", field="SCENARIO", type="bad_file"),
    Case("run {dir}", file="dir", type="bad_file"),
    Case("run {missing}", file="missing", type="bad_file"),
    Case("run {mdf_map} --out {tmp}/o", field="map", type="config_error"),
    Case("run {rndf_mission} --out {tmp}/o", field="mission", type="config_error"),
    Case("run {zero_map} --out {tmp}/o", file="zero", type="bad_file", **H),
    Case("run {nan_pose} --out {tmp}/o", field="start.x_m", type="config_error"),
    Case("run {inf_obstacle} --out {tmp}/o", field="traffic.0.x_m"),
    Case("run --config {binary} --out {tmp}/o", file="binary", field="--config"),
    Case("run --out {plain}", field="--out", type="bad_output"),
    Case("run --out {under_file_dir}", field="--out", type="bad_output"),
    Case("run --set vehicle.length_m=inf --out {tmp}/o", type="config_error"),
    # bench
    Case("bench no_such_benchmark", field="NAME"),
    # sweep (checked before anything is generated or run)
    Case("sweep --maps atlantis --out {tmp}/s", field="--maps", type="bad_value"),
    Case("sweep --kinds teleport --out {tmp}/s", field="--kinds", type="bad_value"),
    Case("sweep --n 0 --out {tmp}/s", field="--n", type="bad_value"),
    Case("sweep --workers 0 --out {tmp}/s", field="--workers", type="bad_value"),
    Case("sweep --n many", field="--n", type="usage"),
    Case("sweep --engine warp", field="--engine", type="usage"),
    Case("sweep --out {plain}", field="--out", type="bad_output"),
    # serve (no --json): address, port, workers, state dir, config
    Case("serve --host", json=False, extra=("not a host",), field="--host", type="usage"),
    Case("serve --host no_such_host!", json=False, field="--host"),
    Case("serve --set service.host=bad/host", json=False, field="service.host"),
    Case("serve --port 70000", json=False, field="--port"),
    Case("serve --port -1", json=False, field="--port"),
    Case("serve --port nan", json=False, field="--port"),
    Case("serve --workers 0", json=False, field="--workers"),
    Case("serve --state-dir {plain}", json=False, field="--state-dir", type="bad_output"),
    Case("serve --state-dir {under_file_dir}", json=False, field="--state-dir"),
    Case("serve --config {binary}", json=False, file="binary", type="bad_file"),
    Case("serve --config {zero}", json=False, file="zero", **H),
    # paths the OS cannot take: empty, a NUL byte, too long
    Case("map info", extra=("",), field="FILE", type="bad_file"),
    Case("map info", extra=("a\0b",), field="FILE", type="bad_file"),
    Case("config check", extra=("",), field="FILE", type="bad_file"),
    Case("run --out {tmp}/o", extra=("",), field="SCENARIO", type="bad_file"),
    Case("run --out", extra=("",), field="--out", type="bad_output"),
    Case("map plot darpa_sample -o", extra=("a\0b.png",), field="--output", type="bad_output"),
    Case("map export darpa_sample -o", extra=("x" * 5000 + ".geojson",), field="--output",
         type="bad_output"),
    Case("serve --host 192.0.2.1 --state-dir", extra=("",), json=False, field="--state-dir"),
    # usage errors of the top level
    Case("", type="usage"),
    Case("no-such-command", type="usage"),
    Case("map info darpa_sample --no-such-option", type="usage"),
]
SAFE = [c for c in CASES if not c.hazardous]
HAZARDOUS = [c for c in CASES if c.hazardous]


def check(case: Case, files: dict[str, str], code: int, out: str, err: str) -> None:
    """The assertions every case must pass."""
    assert code == case.code, f"exit {code}, expected {case.code}; stderr: {err}"
    assert "Traceback" not in err, err
    assert err.strip(), "no message on stderr"
    if not case.json:
        assert out == "", f"stdout not empty: {out!r}"
        return
    doc = json.loads(out)  # exactly one JSON document (json.loads refuses trailing data)
    if isinstance(doc, list):  # map info with several files: the failed entries
        failed = [d for d in doc if "error" in d]
        assert failed, doc
        error = failed[0]["error"]
    else:
        error = doc["error"]
    assert isinstance(error, dict), doc
    assert error["code"] == case.code and error["message"], error
    if case.type is not None:
        assert error["type"] == case.type, error
    if case.field is not None:
        assert error.get("field") == case.field, error
    if case.file is not None:
        assert error.get("file") == files[case.file], error


@pytest.mark.parametrize("case", SAFE, ids=[c.id for c in SAFE])
def test_bad_argument(case: Case, files: dict[str, str], capsys: pytest.CaptureFixture) -> None:
    code = main(case.words(files))
    out, err = capsys.readouterr()
    check(case, files, code, out, err)


# ------------------------------------------------------------ the endless reads, in a child

_CHILD = textwrap.dedent("""
    import contextlib, io, json, resource, signal, sys
    resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))  # an endless read dies

    def alarm(*_):
        raise TimeoutError("the command did not finish in 10 s")

    signal.signal(signal.SIGALRM, alarm)
    from ssti_plan.cli import main

    results = []
    for argv in json.loads(sys.stdin.read()):
        out, err = io.StringIO(), io.StringIO()
        signal.alarm(10)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = main(argv)
        except BaseException as exc:  # the old code: a traceback-worthy escape
            code = f"raised {type(exc).__name__}: {exc}"
            err.write("Traceback (escaped main): " + code)
        finally:
            signal.alarm(0)
        results.append([code, out.getvalue(), err.getvalue()])
    sys.__stdout__.write(json.dumps(results))
""")


@pytest.fixture(scope="module")
def hazardous_results(files: dict[str, str]) -> dict[str, tuple]:
    argvs = [c.words(files) for c in HAZARDOUS]
    proc = subprocess.run([sys.executable, "-c", _CHILD], input=json.dumps(argvs),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return {c.id: tuple(r) for c, r in zip(HAZARDOUS, json.loads(proc.stdout), strict=True)}


@pytest.mark.parametrize("case", HAZARDOUS, ids=[c.id for c in HAZARDOUS])
def test_bad_file_never_read_endlessly(case: Case, files: dict[str, str],
                                       hazardous_results: dict[str, tuple]) -> None:
    code, out, err = hazardous_results[case.id]
    check(case, files, code, out, err)


# ------------------------------------------------------------ the rest of the contract


def test_internal_error_is_exit_1_without_traceback(monkeypatch, capsys) -> None:
    from ssti_plan.cli.commands import map as map_cmd

    def boom(*_a, **_k):
        raise RuntimeError("simulated bug")

    monkeypatch.setattr(map_cmd, "info_record", boom)
    monkeypatch.delenv("SSTI_PLAN_DEBUG", raising=False)
    code = main(["map", "info", "darpa_sample", "--json"])
    out, err = capsys.readouterr()
    assert code == 1
    assert "Traceback" not in err and "please report" in err and "simulated bug" in err
    assert json.loads(out)["error"] == {
        "code": 1, "type": "internal", "message": "internal error: RuntimeError: simulated bug"}


def test_human_errors_go_to_stderr_only(files: dict[str, str], capsys) -> None:
    assert main(["map", "info", files["dir"]]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"ssti-plan map: {files['dir']}: is a directory")


def test_bounded_read_refuses_procfs_files_that_grow_past_the_limit(capsys) -> None:
    # /proc/self/pagemap reports size 0 and reads far past 64 MiB: the read stops at the limit
    if not os.path.exists("/proc/self/pagemap"):
        pytest.skip("no procfs")
    assert main(["map", "info", "/proc/self/pagemap", "--json"]) == 2
    assert "limit" in json.loads(capsys.readouterr().out)["error"]["message"]


def test_map_info_list_keeps_good_files(files: dict[str, str], capsys) -> None:
    assert main(["map", "info", "darpa_sample", files["dir"], "--json"]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert doc[0]["file"] == "darpa_sample" and doc[0]["segments"] == 13
    assert doc[1]["file"] == files["dir"] and doc[1]["error"]["type"] == "bad_file"


def test_no_route_document_is_the_route_answer(capsys) -> None:
    main(["route", "darpa_sample", "--from", "1.1.1", "--to", "1.2.6", "--exclude",
          "1.2.5-1.2.6", "--json"])
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] is False and doc["no_route"]["leg"] == 0
    assert doc["excluded"] == doc["no_route"]["excluded"] == ["1.2.5", "1.2.6"]
    assert doc["error"]["leg"] == 0 and doc["error"]["to_id"] == "1.2.6"


@pytest.mark.parametrize("argv", [
    ["map", "info", "/dev/zero", "--json"],
    ["maneuver", "turnaround", "--road-width-m", "7", "--lanes-each-way", "1", "--min-turn-radius-m",
     "1e308", "--json"],
])
def test_console_end_to_end(argv: list[str]) -> None:
    import resource

    def limit_memory() -> None:  # a regression reading /dev/zero dies at 2 GiB, not at OOM
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))

    proc = subprocess.run([sys.executable, "-m", "ssti_plan.cli", *argv], capture_output=True,
                          text=True, timeout=120, preexec_fn=limit_memory)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr and proc.stderr.strip()
    assert json.loads(proc.stdout)["error"]["code"] == 2


def test_case_table_covers_every_sub_command() -> None:
    from ssti_plan.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    covered = {c.argv.split()[0] for c in CASES if c.argv}
    assert set(sub.choices) <= covered, set(sub.choices) - covered
    nested = {"map": {"info", "check", "plot", "export"}, "config": {"show", "check"},
              "maneuver": {"lane-change", "turnaround"}, "commonroad": {"solve", "export"}}
    for cmd, actions in nested.items():
        assert actions <= {c.argv.split()[1] for c in CASES if c.argv.startswith(cmd + " ")}


def test_exit_codes_in_docs_match_the_constants() -> None:
    from ssti_plan.cli import errors

    table = Path(__file__).resolve().parents[2].joinpath("docs", "cli.md").read_text()
    for name in ("EXIT_OK", "EXIT_INTERNAL", "EXIT_BAD_INPUT", "EXIT_NO_ROUTE",
                 "EXIT_INFEASIBLE", "EXIT_NOT_COMPLETED", "EXIT_INTERRUPTED"):
        assert f"| {getattr(errors, name)} |" in table, name
    for kind in errors.ERROR_TYPES:
        assert f"`{kind}`" in table, kind


def test_debug_env_adds_the_traceback(monkeypatch, capsys) -> None:
    from ssti_plan.cli.commands import map as map_cmd

    monkeypatch.setattr(map_cmd, "info_record", lambda *_: 1 / 0)
    monkeypatch.setenv("SSTI_PLAN_DEBUG", "1")
    assert main(["map", "info", "darpa_sample"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_serve_port_in_use_names_the_port(capsys) -> None:
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["serve", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert f"cannot listen on 127.0.0.1:{port}" in err and "Traceback" not in err


@pytest.mark.parametrize("argv", [["run", "--list", "--json"], ["bench", "--list", "--json"]])
def test_list_with_json_is_one_document(argv: list[str], capsys) -> None:
    assert main(argv) == 0
    rows = json.loads(capsys.readouterr().out)
    assert rows and all("name" in r for r in rows)
