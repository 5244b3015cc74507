"""The results on disk: a Parquet dataset of part files, written as runs finish.

Layout of a campaign folder DIR:

- ``DIR/runs/part-<first run id>-<random>.parquet``: rows, one file per
  finished batch, each written to a temporary name beside it and renamed
  into place (:func:`mmgen.fileio.atomic_path`), so a crash or Ctrl-C loses
  at most the runs in flight and never leaves a torn file.  Temporaries
  start with a dot, which pyarrow's and pandas' dataset readers skip:
  :func:`read_runs` (or ``pyarrow.parquet.read_table("DIR/runs")``) reads the
  table while it grows.
- ``DIR/results/<run id>.npz``: whole results, when the campaign records them;
- ``DIR/campaign.toml``, ``DIR/base.toml``, ``DIR/manifest.json``: the campaign
  as run (so ``--resume`` and ``show`` need nothing else);
- ``DIR/report.md``, ``DIR/figures/``: see :mod:`.report`.

A run id is written at most once: :meth:`Store.write` drops rows whose id
is already stored, so retries, a rerun batch or ``--resume`` never
duplicate a row.
"""
from __future__ import annotations

import json
import threading
import uuid
from dataclasses import asdict
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from mmgen.fileio import atomic_path, atomic_write_bytes, atomic_write_text

from mmgen.runtime.scenario import PAPER_L, ScenarioDefaults
from mmgen.runtime.campaign.schema import FIXED, SCHEMA_VERSION, VERSION_KEY, arrow_schema


class StoreError(RuntimeError):
    """A campaign folder that cannot be used as asked (one line)."""


class Store:
    """The rows of one campaign under ``directory``.

    ``columns``: its varied values [(name, integer?)] (a CampaignSpec's
    ``columns``); None takes them from the stored part files, or else from
    the first rows written (every key that is not a fixed column).
    """

    def __init__(self, directory, columns=None):
        self.directory = Path(directory)
        self.parts = self.directory / "runs"
        self.results = self.directory / "results"
        self._schema = arrow_schema(columns) if columns is not None else None
        self._lock = threading.Lock()
        self._done: set | None = None

    @property
    def schema(self) -> pa.Schema:
        if self._schema is None:
            files = self._part_files()
            self._schema = pq.read_schema(files[0]) if files else arrow_schema(())
        return self._schema

    def _schema_for(self, rows) -> pa.Schema:
        if self._schema is None and not self._part_files():
            varied = {}
            for row in rows:
                for key, value in row.items():
                    if key not in FIXED and not key.startswith("_") and value is not None:
                        varied.setdefault(key, isinstance(value, int) and not isinstance(value, bool))
            self._schema = arrow_schema(list(varied.items()))
        return self.schema

    def _part_files(self) -> list:
        if not self.parts.is_dir():
            return []
        return sorted(p for p in self.parts.glob("part-*.parquet") if not p.name.startswith("."))

    def done(self) -> set:
        """Ids of the runs already stored."""
        with self._lock:
            if self._done is None:
                done = set()
                for path in self._part_files():
                    done.update(pq.read_table(path, columns=["run_id"]).column("run_id").to_pylist())
                self._done = done
            return set(self._done)

    def write(self, rows) -> int:
        """Store the rows not stored yet as one part file; returns how many were new."""
        self.done()
        with self._lock:
            fresh, seen = [], set()
            for row in rows:
                if row["run_id"] in self._done or row["run_id"] in seen:
                    continue
                seen.add(row["run_id"])
                fresh.append(row)
            if not fresh:
                return 0
            self.parts.mkdir(parents=True, exist_ok=True)
            clean = []
            for row in fresh:
                row = dict(row)
                blob = row.pop("_result", None)
                if blob is not None:
                    self.results.mkdir(parents=True, exist_ok=True)
                    atomic_write_bytes(self.results / f"{row['run_id']}.npz", blob)
                clean.append(row)
            table = pa.Table.from_pylist(clean, schema=self._schema_for(clean))
            target = self.parts / f"part-{clean[0]['run_id']}-{uuid.uuid4().hex[:8]}.parquet"
            with atomic_path(target) as temporary:
                pq.write_table(table, temporary)
            self._done.update(seen)
            return len(clean)

    def table(self) -> pa.Table:
        """Every stored row (in no particular order)."""
        files = self._part_files()
        if not files:
            return self.schema.empty_table()
        tables = [pq.read_table(path) for path in files]
        return pa.concat_tables(tables, promote_options="permissive")

    def rows(self) -> list:
        return self.table().to_pylist()

    def __len__(self) -> int:
        return len(self.done())


# ------------------------------------------------------------ campaign folders

MANIFEST = "manifest.json"
# Older results schemas whose folders a campaign resumes into: each later one only added columns
# (2: detours_taken), which the older rows read as null.
READS_SCHEMAS = (1, 2)     # older rows read on; columns they lack are null


def open_campaign_folder(directory, spec, resume: bool) -> Store:
    """(spec, store) of campaign ``spec`` in ``directory``: new, or (``resume``) the same campaign's.

    A folder begun earlier gives back the spec with the limit floor and detours its random
    layouts were made with (:func:`recorded_random_defaults`), so a resumed campaign's rows
    are those of one campaign even after the defaults of new scenarios changed.

    Refuses (StoreError) a folder that holds another campaign, or this one's
    rows without ``resume``.
    """
    directory = Path(directory)
    manifest_path = directory / MANIFEST
    store = Store(directory, spec.columns)
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise StoreError(f"{manifest_path} is unreadable ({exc}); use another --output") from None
        if manifest.get("digest") != spec.digest:
            raise StoreError(f"{directory} holds campaign {manifest.get('name')!r} from a different campaign "
                             f"file (or base scenario); use another --output")
        version = manifest.get("schema_version")
        if version != SCHEMA_VERSION and version not in READS_SCHEMAS:
            raise StoreError(f"{directory} was written with results schema {version}, "
                             f"this mmgen writes {SCHEMA_VERSION}; use another --output")
        if len(store) and not resume:
            raise StoreError(f"{directory} already holds {len(store)} of the {len(spec.runs())} runs of this "
                             f"campaign; add --resume to run only the missing ones")
        if version != SCHEMA_VERSION:
            # an older schema's rows stay as they are (the columns added since read as null: not
            # recorded); the rows from here on are this schema's, and the manifest says so
            manifest.update(schema_version=SCHEMA_VERSION, rows_of_older_schemas=sorted(
                set(manifest.get("rows_of_older_schemas", [])) | {version}))
            try:
                atomic_write_text(manifest_path, json.dumps(manifest, indent=2) + "\n")
            except OSError as exc:
                raise StoreError(f"cannot write {manifest_path}: {exc.strerror or exc}") from None
        return spec.with_random_defaults(recorded_random_defaults(manifest)), store
    if directory.exists() and any(directory.iterdir()):
        raise StoreError(f"{directory} exists and is not a campaign folder; use a new or empty --output")
    try:
        directory.mkdir(parents=True, exist_ok=True)
        atomic_write_text(directory / "campaign.toml", spec.text)
        if spec.base_text:
            atomic_write_text(directory / "base.toml", spec.base_text)
        atomic_write_text(manifest_path, json.dumps({
            "name": spec.name, "digest": spec.digest, "schema_version": SCHEMA_VERSION,
            "runs": len(spec.runs()), "base": spec.base_kind,
            "random_defaults": asdict(spec.random_defaults),
            "source": spec.source}, indent=2) + "\n")
    except OSError as exc:
        raise StoreError(f"cannot write the campaign folder {directory}: {exc.strerror or exc}") from None
    return spec, store


def recorded_random_defaults(manifest: dict) -> ScenarioDefaults:
    """The limit floor and detours a folder's random layouts were made with: its manifest's record,
    else the paper's L (limit floor 0, no detours), which every random layout got before the
    folders recorded it (issue 20)."""
    if "random_defaults" not in manifest:
        return PAPER_L
    record = manifest["random_defaults"]
    floor = record.get("limit_floor") if isinstance(record, dict) else None
    detours = record.get("detours") if isinstance(record, dict) else None
    if (not isinstance(floor, (int, float)) or isinstance(floor, bool) or not floor >= 0
            or not isinstance(detours, int) or isinstance(detours, bool) or detours < 0):
        raise StoreError(f"{MANIFEST}: random_defaults: expected {{\"limit_floor\": a number >= 0, "
                         f"\"detours\": an integer >= 0}}, got {json.dumps(record)[:80]}")
    return ScenarioDefaults(limit_floor=float(floor), detours=detours)


def load_campaign_folder(directory):
    """(spec, store) of a campaign folder written by :func:`open_campaign_folder`."""
    from mmgen.runtime.campaign.spec_file import campaign_from_toml

    directory = Path(directory)
    if not (directory / MANIFEST).is_file():
        raise StoreError(f"{directory} is not a campaign folder (no {MANIFEST})")
    text = (directory / "campaign.toml").read_text()
    base = directory / "base.toml"
    spec = campaign_from_toml(text, str(directory / "campaign.toml"), base_dir=directory,
                              base_text=base.read_text() if base.exists() else None)
    try:
        manifest = json.loads((directory / MANIFEST).read_text())
    except (OSError, ValueError) as exc:
        raise StoreError(f"{directory / MANIFEST} is unreadable ({exc})") from None
    spec = spec.with_random_defaults(recorded_random_defaults(manifest))
    return spec, Store(directory, spec.columns)


def read_runs(directory):
    """The rows of the campaign folder ``directory``, one per run, in run-id order.

    A pandas DataFrame when pandas is installed (``pip install 'mmgen[analysis]'``),
    else the pyarrow Table: pandas is not a dependency of mmgen, and a loader that
    demanded it would fail on a plain install.  Reads the part files that are there,
    so a campaign still running gives the runs finished so far.
    """
    directory = Path(directory)
    if not (directory / "runs").is_dir():
        raise StoreError(f"{directory} is not a campaign folder (no runs/ folder)")
    table = Store(directory).table()
    if table.num_rows:
        table = table.sort_by("run_id")
    try:
        import pandas  # noqa: F401  (only whether it is there)
    except ImportError:
        return table
    return table.to_pandas()


def schema_version(path) -> int | None:
    """The results schema version a part file was written with."""
    metadata = pq.read_schema(path).metadata or {}
    value = metadata.get(VERSION_KEY)
    return int(value) if value is not None else None
