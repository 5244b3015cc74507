"""What both forms of ``mmgen tune`` (one scenario: :mod:`.tune`, a fleet: :mod:`.tune_fleet`) do the same way:
the error lines, the progress line per round, the evaluator of --workers/--scheduler, the report folder,
and the command line that reproduces a search."""
from __future__ import annotations

import shlex
import sys
from contextlib import contextmanager
from pathlib import Path

from mmgen import exits

EXIT_INTERRUPTED = 130
# The step cap of a search's runs (step attempts, accepted + rejected).  Measured on 120 runs of four
# searches (README, tuning): the given weights take 1e4 attempts, arriving candidates 1.3e3 to 1.2e5,
# far-off ones up to 3e5 (20 s for one (4,3,7,7) run); 1e5 trims the tail.
DEFAULT_MAX_STEPS = 100_000


def fail(problems, source=None, status: int = exits.USAGE) -> int:
    """Print each problem on its own line; ``status``: a file that is there but cannot be read is the
    environment's fault (exit 3, as every other command says it), the rest is bad input (exit 2)."""
    prefix = f"{source}: " if source else ""
    for line in problems:
        print(f"mmgen tune: error: {prefix}{line}", file=sys.stderr)
    return status


class Printer:
    """One line per round on stderr: the best so far."""

    def __init__(self, quiet: bool, budget: int):
        self.quiet, self.budget = quiet, budget
        self.generation, self.best, self.count = None, None, 0

    def __call__(self, trial):
        if self.generation is not None and trial.generation != self.generation:
            self.flush()
        self.generation = trial.generation
        self.count += 1
        if self.best is None or (trial.cost, trial.number) < (self.best.cost, self.best.number):
            self.best = trial

    def flush(self):
        if self.quiet or self.best is None:
            return
        b = self.best.record
        what = b.get("status") or f"{b.get('arrived')}/{b.get('runs')} arrived"
        arrival = f", all arrived by t = {b['arrival']:.4g}" if b.get("arrival") else ""
        print(f"  round {self.generation}: {self.count}/{self.budget} evaluated; best cost {self.best.cost:.5g} "
              f"(trial {self.best.number}: {what}{arrival})", file=sys.stderr, flush=True)


@contextmanager
def open_evaluator(args, store=None):
    """The campaign engine's evaluator for ``--workers``/``--scheduler``; None (after a one-line message)
    when the cluster cannot be started or reached."""
    from mmgen.runtime.campaign import dask as executor

    from mmgen.runtime.tuning.evaluate import CampaignEvaluator

    if args.scheduler is None and args.workers == 1:
        yield CampaignEvaluator(None, store, args.solver_dir)
        return
    try:
        context = executor.connect(args.scheduler) if args.scheduler else executor.local_cluster(args.workers)
        client = context.__enter__()
    except Exception as exc:        # noqa: BLE001 - whatever the cluster says, in one line
        where = f"the scheduler {args.scheduler}" if args.scheduler else f"a local cluster of {args.workers} workers"
        text = str(exc).strip().splitlines()
        print(f"mmgen tune: error: cannot reach {where}: {text[0] if text else type(exc).__name__}", file=sys.stderr)
        yield None
        return
    try:
        if not args.quiet and args.scheduler:
            print(f"evaluating on {args.scheduler} (dashboard {executor.dashboard_address(client)})", file=sys.stderr)
        yield CampaignEvaluator(client, store, args.solver_dir)
    finally:
        context.__exit__(None, None, None)


def path_problems(args, shape, output: Path, report: Path) -> int | None:
    """Before any work: -o, --report and the solver folder checked by the output rule (mmgen.paths);
    an exit status after one line each when one is unusable, else None."""
    from mmgen.runtime.base.outputs import Output, exit_status, output_problems
    from mmgen.runtime.solvers import solver_dir_problem

    problems = output_problems([Output("--output", output), Output("--report", report, folder=True)],
                               inputs=[args.campaign or args.scenario])
    for problem in problems:
        print(f"mmgen tune: error: {problem.line}", file=sys.stderr)
    if problems:
        return exit_status(problems)
    line = solver_dir_problem([shape], args.solver_dir)
    if line:
        print(f"mmgen tune: error: {line}", file=sys.stderr)
        return exits.USAGE
    return None


def build_solver(shape, args) -> int | None:
    """The shape's solver generated and compiled here once (workers only load it); an exit status after
    one line when it cannot be had (2 a solver folder unusable as given, 3 no compiler, cannot write)."""
    from mmgen.build import CompilerError, OutputError
    from mmgen.paths import OutputPathError
    from mmgen.runtime.solvers import load_solver, solver_dir_option

    try:
        load_solver(shape, args.solver_dir)
    except OutputPathError as exc:
        print(f"mmgen tune: error: {exc.line(solver_dir_option(args.solver_dir))}", file=sys.stderr)
        return exits.USAGE
    except (OutputError, CompilerError, OSError) as exc:
        text = str(exc).strip().splitlines()
        print(f"mmgen tune: error: cannot build the solver of {shape.name}: "
              f"{text[0] if text else type(exc).__name__}", file=sys.stderr)
        return exits.ENVIRONMENT
    return None


def prepare_report(report: Path, args) -> int | None:
    """Create the report folder; a new search (--force without --resume) clears its journal and runs.

    Returns an exit status when the folder cannot be made, else None.
    """
    import shutil

    try:
        report.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"mmgen tune: error: cannot create {report}: {exc.strerror}", file=sys.stderr)
        return exits.ENVIRONMENT
    if args.force and not args.resume:
        journal = report / "journal.jsonl"
        if journal.exists():
            journal.unlink()
        if (report / "runs").exists():
            shutil.rmtree(report / "runs")
    return None


def step_cap(args) -> int | None:
    """--max-steps as the problems take it (None: no cap of the search's own)."""
    return args.max_steps or None


def report_store(report: Path):
    """The campaign store of the search's runs in the report folder (its runs/ table)."""
    from mmgen.runtime.campaign import Store

    return Store(report)


def command_line(args) -> str:
    """The command that reproduces this search, for the report."""
    words = ["mmgen", "tune"]
    if args.scenario:
        words.append(args.scenario)
    if args.campaign:
        words += ["--campaign", args.campaign]
    words += ["-o", str(args.output_path), "--budget", str(args.budget), "--seed", str(args.seed)]
    if args.popsize:
        words += ["--popsize", str(args.popsize)]
    if args.train:
        words += ["--train", str(args.train)]
    if args.max_steps != DEFAULT_MAX_STEPS:
        words += ["--max-steps", str(args.max_steps)]
    if args.elitist:
        words.append("--elitist")
    return " ".join(shlex.quote(w) for w in words)
