"""The mutation score table from mutate.py's JSON records and the equivalence judgements.

    python tests/mutation/report.py tests/mutation/results

Reads ``<target>.json`` (the sampled run, before and after) and any ``<target>-rerun*.json``
(the same mutants run again with --only: against tests written for them, where a mutant killed
counts as killed after; or in both stages, which replaces a first run that ended in "error"), and ``equivalent.json`` beside this file ({target: {id: why}}).
Prints a Markdown table: per file the mutants, the sample, killed before and after (timeouts
apart), the survivors judged equivalent and those that are not, and the score after over the
non-equivalent mutants.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

ORDER = ["model", "layout", "printed", "scenario", "checks", "toml_io", "result", "integrator"]


def load(folder: Path, target: str):
    base = json.loads((folder / f"{target}.json").read_text())
    mutants = {m["ident"]: m for m in base["mutants"]}
    # a run without --tests-before has one verdict per mutant, the after one: no before column then
    before = {i: m["verdicts"][0] for i, m in mutants.items() if m["verdicts"][0].get("stage") == "before"}
    after = {i: m["verdicts"][-1] for i, m in mutants.items()}
    for rerun in sorted(folder.glob(f"{target}-rerun*.json")):
        for m in json.loads(rerun.read_text())["mutants"]:
            i = m["ident"]
            if i not in after:
                continue
            if len(m["verdicts"]) == 2 and i in before and before[i]["status"] == "error":
                before[i] = m["verdicts"][0]         # run again in both stages (an undecided first run)
                after[i] = m["verdicts"][-1]
            elif after[i]["status"] != "killed":
                after[i] = m["verdicts"][-1]
    return base, mutants, before, after


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    args = parser.parse_args(argv)
    equivalent = json.loads((Path(__file__).with_name("equivalent.json")).read_text())
    print("| file | mutants | sampled | killed before | killed after | timeouts (before / after) | "
          "equivalent | non-equivalent survivors | score after |")
    print("|---|---|---|---|---|---|---|---|---|")
    survivors = []
    for target in ORDER:
        if not (args.folder / f"{target}.json").exists():
            continue
        base, mutants, first, after = load(args.folder, target)
        summary = base["summary"]
        before = [v["status"] for v in first.values()]
        judged = equivalent.get(target, {})
        same = [i for i in mutants if str(i) in judged]
        alive = [i for i, v in after.items() if v["status"] != "killed" and str(i) not in judged]
        killed_after = sum(v["status"] == "killed" for v in after.values())
        decided = len(mutants) - len(same)
        score = f"{killed_after}/{decided} = {100 * killed_after / decided:.0f}%" if decided else "-"
        killed_before, timeouts_before = ((before.count("killed"), before.count("timeout")) if first
                                          else ("not run", "-"))
        print(f"| {summary['file']} | {summary['mutants_total']} | {len(mutants)} | {killed_before} | "
              f"{killed_after} | {timeouts_before} / {sum(v['status'] == 'timeout' for v in after.values())}"
              f" | {len(same)} | {', '.join('#%d' % i for i in alive) or '-'} | {score} |")
        survivors += [(target, i, mutants[i]) for i in alive]
    if survivors:
        print("\nNon-equivalent survivors:")
        for target, i, m in survivors:
            print(f"- {target} #{i} line {m['line']} {m['operator']}: {m['original']!r} -> {m['replacement']!r}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
