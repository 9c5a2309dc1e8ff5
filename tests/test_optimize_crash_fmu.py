"""A worker whose FMU segfaults on some parameter values does not stop the GA: the FMU is built
for the test by the project's builder, with a crash patched into its (shipped) wrapper source."""

from __future__ import annotations

import json
import re
import shutil
import zipfile
from pathlib import Path

from fmpy import read_model_description

from pyorchestrate.build import build_fmu
from pyorchestrate.build.fmu import compile_shared
from pyorchestrate.optimize.run import optimize

PROBE = """within;
model CrashProbe "y = (a - 0.3)^2 + (b - 0.6)^2; its test build segfaults in doStep when a > 0.8"
  parameter Real a = 0.5 "first variable";
  parameter Real b = 0.5 "second variable";
  Real x(start = 0, fixed = true) "a state, so that doStep integrates";
  output Real y "objective";
equation
  der(x) = 1;
  y = (a - 0.3)^2 + (b - 0.6)^2;
end CrashProbe;
"""


def crashing_fmu(tmp: Path) -> Path:
    (tmp / "CrashProbe.mo").write_text(PROBE)
    fmu = tmp / "CrashProbe.fmu"
    build_fmu([tmp / "CrashProbe.mo"], "CrashProbe", fmu)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    first_param = min(v.valueReference for v in md.modelVariables if v.causality == "parameter")
    work = tmp / "unzipped"
    with zipfile.ZipFile(fmu) as z:
        z.extractall(work)
    src = work / "sources" / "fmi2cs.c"
    text = src.read_text()
    hook = "    if (!m) return fmi2Error;\n    if (m->d.state != S_STEP)"
    crash = f"    if (m && m->d.p[{vr['a'] - first_param}] > 0.8) {{ volatile int *np = 0; *np = 1; }}\n"
    assert text.count(hook) == 1
    src.write_text(text.replace(hook, crash + hook))
    compile_shared(
        work / "sources",
        ["fmi2cs.c", "solvers.c", "CrashProbe_model.c"],
        work / "binaries" / "linux64" / "CrashProbe.so",
    )
    out = tmp / "CrashProbeSegfault.fmu"
    with zipfile.ZipFile(out, "w") as z:
        for p in sorted(work.rglob("*")):
            if p.is_file():
                z.write(p, p.relative_to(work).as_posix())
    shutil.rmtree(work)
    return out


def test_segfaulting_fmu_gets_the_penalty_and_the_ga_converges(tmp_path, monkeypatch):
    fmu = crashing_fmu(tmp_path)
    scenario = tmp_path / "crash.toml"
    scenario.write_text(
        f"""name = "crash"
system = "none"
[objective]
name = "crashy_fmu"
module = "{Path(__file__).with_name("crash_objective.py")}"
penalty = 1000.0
options = {{ fmu = "{fmu}" }}
[variables]
"p.a" = {{ lower = 0.0, upper = 1.0 }}
"p.b" = {{ lower = 0.0, upper = 1.0 }}
[algorithm]
method = "ga"
pop_size = 12
n_gen = 8
seed = 3
workers = 2
eval_timeout = 30.0
"""
    )
    monkeypatch.syspath_prepend(str(Path(__file__).parent))  # workers import crash_objective from tests/
    res = optimize(scenario, tmp_path / "out", progress=False, echo=None)
    records = [json.loads(ln) for ln in (tmp_path / "out" / "evaluations.jsonl").read_text().splitlines()]
    crashed = [r for r in records if r["status"] == "crash"]
    assert crashed, "the test must hit the crashing region"
    assert all(r["x"][0] > 0.8 and r["f"] == 1000.0 for r in crashed)
    assert re.search("SIGSEGV|signal 11|-11", crashed[0]["info"]["error"])
    assert all(r["status"] == "ok" for r in records if r["x"][0] <= 0.8)
    assert res.status == "ok" and res.f < 0.01 and abs(res.x[0] - 0.3) < 0.1 and abs(res.x[1] - 0.6) < 0.1
