"""integrator.json from the run's log (the run was stopped after 8 of its 10 mutants, before it wrote its JSON)."""
import json
import re
import sys
from dataclasses import asdict
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import mutate  # noqa: E402

log = (HERE / "integrator.log").read_text().splitlines()
by_id = {m.ident: m for m in mutate.all_mutants("templates/integrator.c.j2")}
out = []
verdict = re.compile(r"(\w+) \((\d+) tests, (\d+) s(?:, (.*))?\)$")
for line in log:
    if not line.startswith("#"):
        continue
    ident = int(line[1:line.index(" ")])
    parts = line[line.index("': ") + 3:].split(" / ")
    m = by_id[ident]
    m.verdicts = []
    for stage, text in zip(("before", "after"), parts):
        v = verdict.match(text.strip())
        m.verdicts.append({"stage": stage, "status": v.group(1), "seconds": float(v.group(3)),
                           "failed_test": v.group(4) or "", "tests": int(v.group(2))})
    m.status, m.status_after = m.verdicts[0]["status"], m.verdicts[-1]["status"]
    m.failed_test = m.verdicts[-1]["failed_test"]
    out.append(m)
# 976: timed out at 3x (264 s) and ran 657 s more in its 12x retry before it was stopped for time
for m in out:
    if m.ident == 976:
        m.verdicts[0].update(status="timeout", seconds=921.0,
                             failed_test="timed out at 3x (264 s); its 12x retry stopped by hand after 657 s")
        m.verdicts[1].update(status="stopped", failed_test="stopped by hand after 76 s, undecided")
        m.status, m.status_after = "timeout", "stopped"
summary = {"target": "integrator", "file": "templates/integrator.c.j2", "mutants_total": len(by_id),
           "sampled": len(out), "seed": 0, "timeout_factor": 3.0, "retry_factor": 4.0,
           "note": "sample 10 drawn; the run was stopped after 8 (time); rebuilt from integrator.log"}
for k, stage in enumerate(("before", "after")):
    st = [m.verdicts[k]["status"] for m in out]
    summary[stage] = {s: st.count(s) for s in ("killed", "timeout", "survived", "error")}
(HERE / "integrator.json").write_text(json.dumps({"summary": summary, "mutants": [asdict(m) for m in out]}, indent=1))
print(summary)
