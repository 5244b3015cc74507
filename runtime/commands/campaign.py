"""``mmgen campaign``: run a campaign file, show one run's scenario, rewrite the report.

    mmgen campaign --example -o mine.toml                 # a commented campaign file
    mmgen campaign mine.toml --output DIR [--workers K] [--scheduler ADDRESS] [--resume]
    mmgen campaign show DIR RUN -o run.toml               # then: mmgen simulate run.toml
    mmgen campaign report DIR                             # the summary and report again

Exit status: 0 every run has its row (whatever its status), 1 some runs
raised (rows with status "error"), 2 bad input (every problem of the file
listed), 3 environment (no compiler, cluster unreachable, folder unwritable),
130 / 143 interrupted by Ctrl-C / SIGTERM (the rows so far are kept;
``--resume`` does the rest).
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from mmgen import exits

EXAMPLE = "example.toml"
INTERRUPTED = 130


def example_text() -> str:
    from importlib.resources import files

    return files("mmgen.runtime.campaign").joinpath(EXAMPLE).read_text()


def add_arguments(parser) -> None:
    from mmgen.commands.rules import count

    parser.add_argument("items", nargs="*", metavar="FILE | show DIR RUN | report DIR",
                        help="a campaign file to run; 'show DIR RUN' writes run RUN's scenario; "
                             "'report DIR' rewrites DIR/report.md and the figures")
    parser.add_argument("--example", action="store_true", help="write a commented campaign file")
    parser.add_argument("--output", "-o", default=None, metavar="DIR | FILE",
                        help="the campaign folder (running); the scenario file (show); the file (--example)")
    parser.add_argument("--workers", "-w", type=count, default=None, metavar="K",
                        help="worker processes of a local Dask cluster (default: one per core); "
                             "0 runs everything in this process")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="use a running Dask cluster, e.g. tcp://head:8786 (see README)")
    parser.add_argument("--resume", action="store_true", help="run only the runs missing from DIR")
    parser.add_argument("--batch-size", type=count, default=None, metavar="B",
                        help="runs per Dask task (default: shrinking batches, each 1/(2 x workers) of the runs left, 1 to 64)")
    parser.add_argument("--force", "-f", action="store_true", help=argparse.SUPPRESS)   # accepted, changes nothing
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress bar and no summary")


def run(args) -> int:
    """The command; a MemoryError left (none foreseen: the settings are bounded) is one line, exit 3."""
    from mmgen.runtime.commands.common import out_of_memory

    try:
        return _run_command(args)
    except MemoryError:
        return out_of_memory("campaign")


def _run_command(args) -> int:
    from mmgen.commands.rules import UsageError

    items = list(args.items)
    if args.example:
        if items:
            raise UsageError("--example takes no file (it writes one)")
        return _write(example_text(), args.output, "the example campaign")
    if not items:
        raise UsageError("expected a campaign FILE (or show DIR RUN, report DIR, --example)")
    if items[0] == "show" and not Path("show").is_file():
        if len(items) != 3:
            raise UsageError("usage: mmgen campaign show DIR RUN [-o run.toml]")
        return _show(items[1], items[2], args)
    if items[0] == "report" and not Path("report").is_file():
        if len(items) != 2:
            raise UsageError("usage: mmgen campaign report DIR")
        return _report(items[1], args)
    if len(items) != 1:
        raise UsageError(f"expected one campaign file, got {len(items)} arguments")
    return _run(items[0], args)


def _problems(path, exc) -> int:
    for line in exc.problems:
        print(f"{path}: {line}", file=sys.stderr)
    print(f"{path}: {len(exc.problems)} problem{'s' if len(exc.problems) != 1 else ''}", file=sys.stderr)
    return exc.exit_status


def _write(text: str, output, what: str) -> int:
    """Write FILE (or standard output for None or '-'); a file that exists is replaced, as by every command."""
    from mmgen.runtime.commands.common import write_output

    if output is None or output == "-":
        sys.stdout.write(text)
        return exits.DONE
    path = Path(output)
    failed = write_output("campaign", path, text)
    if failed is not None:
        return failed
    print(f"wrote {path}: {what}", file=sys.stderr)
    return exits.DONE


def _open_folder(directory):
    """(spec, store) of a campaign folder, or the exit status after saying why it cannot be read."""
    from mmgen.runtime.campaign.spec_file import CampaignError
    from mmgen.runtime.campaign.store import StoreError, load_campaign_folder

    try:
        return load_campaign_folder(directory)
    except StoreError as exc:
        print(f"mmgen campaign: error: {exc}", file=sys.stderr)
        return exits.USAGE
    except CampaignError as exc:
        return _problems(Path(directory) / "campaign.toml", exc)


def _show(directory, run_id, args) -> int:
    from mmgen.runtime.scenario.toml_format import scenario_to_toml

    opened = _open_folder(directory)
    if isinstance(opened, int):
        return opened
    spec, _ = opened
    try:
        run = spec.run(run_id)
    except KeyError:
        print(f"mmgen campaign: error: no run {run_id!r} in {directory} (runs 000000..{len(spec.runs()) - 1:06d})",
              file=sys.stderr)
        return exits.USAGE
    text = scenario_to_toml(run.scenario())
    code = _write(text, args.output, f"run {run.run_id} of campaign {spec.name!r}")
    if code == exits.DONE and args.output not in (None, "-"):
        print(f"reproduce it: mmgen simulate {args.output}{run.simulate_flags}", file=sys.stderr)
    return code


def _report(directory, args) -> int:
    from mmgen.runtime.campaign.report import summary_lines, write_report

    opened = _open_folder(directory)
    if isinstance(opened, int):
        return opened
    spec, store = opened
    rows = store.rows()
    write_report(spec, rows, directory)
    if not args.quiet:
        print("\n".join(summary_lines(spec, rows, directory)))
    return exits.DONE


class _Progress:
    """A bar over the campaign's runs with the running success rate (quiet off a terminal)."""

    def __init__(self, total: int, done_rows, quiet: bool):
        from tqdm import tqdm

        self.successes = sum(bool(r) for r in done_rows)
        self.count = len(done_rows)
        self.bar = tqdm(total=total, initial=self.count, desc="runs", unit="run", file=sys.stderr,
                        disable=quiet or not sys.stderr.isatty(), dynamic_ncols=True, mininterval=0.2)
        self._postfix()

    def _postfix(self):
        if self.count:
            self.bar.set_postfix_str(f"success {100 * self.successes / self.count:.1f}% of {self.count}",
                                     refresh=False)

    def __call__(self, rows):
        self.count += len(rows)
        self.successes += sum(bool(r["success"]) for r in rows)
        self._postfix()
        self.bar.update(len(rows))

    def close(self):
        self.bar.close()


def _run(path, args) -> int:
    from filelock import FileLock, Timeout

    from mmgen.commands.rules import UsageError

    from mmgen.runtime.base.outputs import Output, exit_status, output_problems
    from mmgen.runtime.campaign.report import summary_lines, write_report
    from mmgen.runtime.campaign.runner import run_campaign
    from mmgen.runtime.campaign.spec_file import CampaignError, read_campaign
    from mmgen.runtime.campaign.store import StoreError, open_campaign_folder

    if args.output is None:
        raise UsageError("--output DIR is required: the folder of the results")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers starts a local cluster; --scheduler uses a running one: give one of them")
    if not Path(path).is_file():
        raise UsageError(f"campaign file {path} does not exist")
    try:
        spec = read_campaign(path)
    except CampaignError as exc:
        return _problems(path, exc)
    directory = Path(args.output)
    problems = output_problems([Output("--output", directory, folder=True)], inputs=[path])
    for problem in problems:
        print(f"mmgen campaign: error: {problem.line}", file=sys.stderr)
    if problems:
        return exit_status(problems)
    try:
        spec, store = open_campaign_folder(directory, spec, args.resume)
    except StoreError as exc:
        print(f"mmgen campaign: error: {exc}", file=sys.stderr)
        return exits.USAGE
    lock = FileLock(str(directory / ".campaign.lock"))
    try:
        lock.acquire(timeout=0)
    except Timeout:
        print(f"mmgen campaign: error: {directory} is in use by another mmgen campaign", file=sys.stderr)
        return exits.USAGE
    try:
        return _execute(spec, store, directory, args, run_campaign, summary_lines, write_report)
    finally:
        lock.release()


def _execute(spec, store, directory, args, run_campaign, summary_lines, write_report) -> int:
    runs = spec.runs()
    done = store.done()
    todo = [r for r in runs if r.run_id not in done]
    workers = args.workers if args.workers is not None else (os.cpu_count() or 1)
    where = (f"the cluster at {args.scheduler}" if args.scheduler else
             "this process" if workers == 0 else f"a local cluster of {workers} worker process"
             f"{'es' if workers != 1 else ''}")
    if not args.quiet:
        print(f"campaign {spec.name}: {len(runs)} runs, {len(done)} done, {len(todo)} to run on {where}; "
              f"results in {directory}", file=sys.stderr)
    interrupted = False
    started = time.perf_counter()
    terminated = []
    previous_term = _terminate_as_interrupt(terminated)
    try:
        if todo:
            code, interrupted = _run_todo(spec, store, todo, args, workers, run_campaign, done)
            if code:
                return code
    finally:
        signal.signal(signal.SIGTERM, previous_term)
    rows = store.rows()
    elapsed = time.perf_counter() - started
    try:
        write_report(spec, rows, directory, len(runs))
    except OSError as exc:
        print(f"mmgen campaign: error: cannot write the report: {exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    if not args.quiet:
        print("\n".join(summary_lines(spec, rows, directory, len(runs))))
        print(f"{len(rows) - len(done)} runs in {elapsed:.1f} s; table: {directory / 'runs'} (Parquet), "
              f"report: {directory / 'report.md'}", file=sys.stderr)
    if interrupted:
        print(f"mmgen campaign: interrupted: {len(rows)} of {len(runs)} runs stored in {directory}; "
              f"'mmgen campaign {args.items[0]} --output {directory} --resume' runs the rest", file=sys.stderr)
        return exits.stopped_by(signal.SIGTERM) if terminated else INTERRUPTED
    if len(rows) < len(runs):
        print(f"mmgen campaign: error: {len(runs) - len(rows)} runs have no row", file=sys.stderr)
        return exits.ENVIRONMENT
    return exits.NOT_CONVERGED if any(r["status"] == "error" for r in rows) else exits.DONE


def _terminate_as_interrupt(terminated: list):
    """SIGTERM (a batch system's or kill's stop) ends the campaign like Ctrl-C: rows kept, report written.

    It is noted in ``terminated`` for the exit status 143: the KeyboardInterrupt
    it raises may come back as another one (a run's own interrupt) on its way up.
    """
    def interrupt(signum, frame):
        terminated.append(signum)
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)


def _run_todo(spec, store, todo, args, workers, run_campaign, done):
    """Run the missing runs: (exit status if the environment failed else 0, interrupted?)."""
    if not args.scheduler:
        code = _build_solvers(todo)
        if code:
            return code, False
    previous = [bool(r) for r in store.table().column("success").to_pylist()] if done else []
    progress = _Progress(len(spec.runs()), previous, args.quiet)
    try:
        if args.scheduler or workers > 0:
            code = _on_cluster(spec, store, todo, args, workers, progress, run_campaign)
            if code:
                return code, False
        else:
            run_campaign(todo, store, None, on_rows=progress)
    except KeyboardInterrupt:
        return 0, True
    finally:
        progress.close()
    return 0, False


def _build_solvers(todo) -> int:
    """Generate and compile each shape's solver here first, so workers on this machine only load it."""
    from mmgen.api import OutputError
    from mmgen.build import CompilerError
    from mmgen.paths import OutputPathError

    from mmgen.runtime.solvers import load_solver, solver_dir_option, solver_dir_problem

    shapes = {}
    for run in todo:
        try:
            shapes.setdefault(run.shape.as_tuple(), run.shape)
        except Exception:                   # noqa: BLE001 - the run will be an error row
            continue
    problem = solver_dir_problem(shapes.values())
    if problem:
        print(f"mmgen campaign: error: {problem}", file=sys.stderr)
        return exits.USAGE
    for shape in shapes.values():
        try:
            load_solver(shape)
        except OutputPathError as exc:          # made unusable since it was checked
            print(f"mmgen campaign: error: {exc.line(solver_dir_option())}", file=sys.stderr)
            return exits.USAGE
        except (OutputError, CompilerError, OSError) as exc:
            print(f"mmgen campaign: error: cannot build the solver of {shape.name}: {exc}", file=sys.stderr)
            return exits.ENVIRONMENT
    return 0


def _on_cluster(spec, store, todo, args, workers, progress, run_campaign) -> int:
    from mmgen.runtime.campaign import dask as executor

    try:
        context = executor.connect(args.scheduler) if args.scheduler else executor.local_cluster(workers)
        client = context.__enter__()
    except (OSError, TimeoutError) as exc:
        print(f"mmgen campaign: error: cannot reach the Dask scheduler {args.scheduler}: {exc}", file=sys.stderr)
        return exits.ENVIRONMENT
    try:
        link = executor.dashboard_address(client)
        if link and not args.quiet:
            print(f"Dask dashboard: {link}", file=sys.stderr)
        run_campaign(todo, store, client, batch_size=args.batch_size or None, on_rows=progress)
    finally:
        context.__exit__(None, None, None)
    return 0
