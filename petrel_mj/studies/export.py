"""A finished study as a table where analysts work: CSV (always) and Parquet (``--export``).

The Parquet file (pyarrow) holds the same rows and values as the CSV, typed: ``design_id``
int64, ``status`` and ``error`` strings, range variables and metrics float64 (a metric a
failed design lacks is null), choice variables as their YAML type, ``pareto`` int8 where the
study has objectives. The study travels in the schema's metadata under the key
``petrel_mj.study`` (JSON): its name, description, source file, content hash, the variables
(targets, ranges, choices), the metrics (scenario, metric, unit), objectives and the
petrel-mj version; ``petrel_mj.units`` maps each metric column to its unit. Read it back
with ``pandas.read_parquet(path)`` and the metadata with
``pyarrow.parquet.read_schema(path).metadata``.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import petrel_mj
from petrel_mj.atomic import atomic_path
from petrel_mj.studies.spec import Study, StudyError
from petrel_mj.studies.store import Store, write_csv_atomic
from petrel_mj.studies.summary import pareto_mask

FORMATS = ("csv", "parquet")
METADATA_KEY = b"petrel_mj.study"
UNITS_KEY = b"petrel_mj.units"


def table(study: Study, store: Store) -> tuple[list[str], list[tuple]]:
    """The header and rows of the export: the store's designs in id order, with a
    ``pareto`` flag (1 on the front) when the study has objectives."""
    header = store.columns()
    rows = store.rows()
    if study.objectives:
        mask = pareto_mask(store.records(), study.objectives)
        header = header + ["pareto"]
        rows = [tuple(r) + (1 if m else 0,) for r, m in zip(rows, mask)]
    return header, rows


def export_csv(study: Study, store: Store, path: Path | None = None) -> Path:
    """All stored designs as CSV (beside the store unless ``path``)."""
    path = Path(path) if path else store.path.with_suffix(".csv")
    return write_csv_atomic(path, *table(study, store))


def study_metadata(study: Study) -> dict:
    return {"name": study.name, "description": study.description, "source": study.source,
            "content_hash": study.hash, "seed": study.seed,
            "variables": [v.as_json() for v in study.variables],
            "metrics": [{"column": m.column, "scenario": m.scenario, "metric": m.metric,
                         "unit": m.unit} for m in study.metrics],
            "objectives": [list(o) for o in study.objectives],
            "petrel_mj_version": petrel_mj.__version__}


def export_parquet(study: Study, store: Store, path: Path | None = None) -> Path:
    """All stored designs as Parquet, typed, with the study in the metadata."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        raise StudyError("--export parquet needs pyarrow: pip install 'petrel-mj[study]' "
                         "(or pip install pyarrow)") from None
    path = Path(path) if path else store.path.with_suffix(".parquet")
    header, rows = table(study, store)
    columns = list(zip(*rows)) if rows else [() for _ in header]
    ranges = {v.name for v in study.variables if v.is_range}
    metrics = set(study.metric_columns)
    arrays = []
    for name, values in zip(header, columns):
        if name == "design_id":
            arrays.append(pa.array(values, type=pa.int64()))
        elif name in ("status", "error"):
            arrays.append(pa.array(values, type=pa.string()))
        elif name == "pareto":
            arrays.append(pa.array(values, type=pa.int8()))
        elif name in metrics or name in ranges:
            arrays.append(pa.array([None if v is None or (isinstance(v, float) and math.isnan(v))
                                    else float(v) for v in values], type=pa.float64()))
        else:  # a choice variable: its YAML type (pyarrow infers it)
            arrays.append(pa.array(values))
    metadata = {METADATA_KEY: json.dumps(study_metadata(study), allow_nan=False).encode(),
                UNITS_KEY: json.dumps(study.units).encode()}
    schema = pa.schema([pa.field(n, a.type) for n, a in zip(header, arrays)], metadata=metadata)
    with atomic_path(path, suffix=".tmp.parquet") as tmp:
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), tmp)
    return path


def export(study: Study, store: Store, formats=("csv",)) -> list[Path]:
    """Write the requested formats beside the store (the CSV always)."""
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise StudyError(f"--export: unknown format(s) {', '.join(unknown)} (valid: {', '.join(FORMATS)})")
    written = [export_csv(study, store)]
    if "parquet" in formats:
        written.append(export_parquet(study, store))
    return written
