"""The files a run leaves (README.md, "One run"), each written atomically: a temporary file in
the same folder, then ``os.replace``, so an interrupted run never leaves half a file; and a
whole Run as plain data (``write_run_data``) for the results cache, read back checked."""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import sys
import tempfile
import zipfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from hdsim.config import Config
from hdsim.inputs import read_text
from hdsim.loop_layout import SERIES
from hdsim.network.network import EVENT_FIELDS, REASONS
from hdsim.params import ConfigError, short
from hdsim.sim.loop import Status
from hdsim.sim.metrics import motor_metrics
from hdsim.sim.simulator import ARM_BODIES, Run

TMP_SUFFIX = ".hdsim-tmp"    # of hdsim's temporary files: only those are ever removed


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary file beside ``path`` to write in the block, moved onto ``path`` when the
    block ends (a symlink at ``path`` is replaced, never written through), removed if it
    raises, with the folders made for it that it leaves empty."""
    made: list[Path] = []
    tmp_path = None
    try:
        made = make_folders(path.parent)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
        os.close(fd)
        tmp_path = Path(tmp)
        yield tmp_path
        os.chmod(tmp_path, 0o644)
        os.replace(tmp_path, path)
        made = []
    except OSError as exc:            # pyarrow's (a full disk) name no file: this one
        if exc.filename is not None or exc.errno is None:
            raise
        raise OSError(exc.errno, os.strerror(exc.errno), str(path)) from exc
    finally:
        if tmp_path is not None and tmp_path.exists():
            tmp_path.unlink()
        remove_folders(made)


def make_folders(folder: Path) -> list[Path]:
    """Make ``folder`` and the folders above it that are missing, one by one; the ones it
    made, the deepest first (so that a failure can remove exactly those)."""
    made: list[Path] = []
    here = Path(folder.anchor) if folder.is_absolute() else Path()
    try:
        for part in folder.parts[1 if folder.is_absolute() else 0:]:
            here = here / part
            if not os.path.lexists(here):
                try:
                    here.mkdir()
                    made.insert(0, here)
                except FileExistsError:   # made by another process meanwhile
                    pass
    except BaseException:
        remove_folders(made)
        raise
    if not here.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
    return made


def remove_folders(folders: list[Path]) -> None:
    """rmdir each of ``folders`` (the deepest first) that is empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:               # not empty: another file is in it
            pass


def atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """Call ``write(tmp)`` and move tmp onto ``path`` only once it is complete."""
    with atomic_path(path) as tmp:
        write(tmp)


def remove_stale_temporaries(folder: Path) -> None:
    """Temporary files a killed write of hdsim's left in ``folder`` (``atomic_path``'s, by
    their suffix: a user's own ``.something.tmp`` stays); call it only while nothing else
    writes there (under the folder's lock)."""
    for tmp in folder.glob(f".*{TMP_SUFFIX}") if folder.is_dir() else ():
        if tmp.is_file():
            tmp.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> None:
    atomic_write(path, lambda p: p.write_text(text))


def write_csv(path: Path, rows: Iterable[dict], columns: Sequence[str]) -> None:
    """``rows`` under a header of ``columns``, written atomically. Each row has exactly those
    keys: a value without a column (or a column without a value) is a ValueError naming it,
    and nothing is written."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        if row.keys() != set(columns):
            extra, missing = sorted(row.keys() - set(columns)), sorted(set(columns) - row.keys())
            raise ValueError(f"{path.name}: a row with {', '.join(extra) or 'no'} values without a "
                             f"column and {', '.join(missing) or 'no'} columns without a value")
        writer.writerow(row)
    write_text(path, buf.getvalue())


RESULTS_RECORD = ".hdsim-results.json"   # in an output folder: whose results, and their files
LOCK = ".lock"                           # in an output folder: cli.out_lock's
MAX_RECORD_BYTES = 64 * 2**20            # a record of about a million files


def _record_text(out: Path) -> str:
    """The text of ``out``'s record, read without blocking (a FIFO there is refused, not
    waited on); a ConfigError (a ValueError) or an OSError if it cannot be."""
    return read_text(out / RESULTS_RECORD, f"--out: {out / RESULTS_RECORD}", MAX_RECORD_BYTES)


def check_record(out: Path) -> None:
    """``out``'s record, if there is one, is a regular file hdsim can read: a FIFO, a device
    or a folder of that name is refused in one line (never waited on, nor replaced)."""
    if os.path.exists(out / RESULTS_RECORD):         # a dangling symlink: none
        try:
            _record_text(out)
        except ConfigError as exc:
            raise ConfigError(f"{exc}; remove it or choose another --out") from None


def results_record(out: Path, before_kinds: bool = False,
                   written: bool = True) -> tuple[str | None, list[str]]:
    """(the command whose results ``out`` holds, the files of them it recorded): relative
    paths inside ``out``, to regular files (but not ``written``: also the files recorded
    before they are written; anything else in a damaged or crafted record is passed over);
    (None, []) without a record, or with one of an hdsim before kinds (a list of files)
    unless ``before_kinds``: then (None, its files)."""
    try:
        record = json.loads(_record_text(out))
    except (OSError, ValueError):              # no record, a damaged one, a FIFO: none
        return None, []
    if before_kinds and isinstance(record, list):
        record = {"kind": None, "files": record}
    elif not (isinstance(record, dict) and isinstance(record.get("kind"), str)
              and isinstance(record.get("files"), list)):
        return None, []
    inside = os.path.realpath(out) + os.sep

    def ours(name) -> bool:
        return (isinstance(name, str) and not Path(name).is_absolute()
                and ".." not in Path(name).parts and name not in (RESULTS_RECORD, LOCK)
                and os.path.realpath(out / name).startswith(inside)
                and (not written or (out / name).is_file()))

    return record["kind"], [n for n in record["files"] if ours(n)]


def holds_results(out: Path) -> bool:
    """Whether ``out`` holds anything but its lock, its record and hdsim's temporaries."""
    try:
        names = os.listdir(out)
    except OSError:
        return False
    return any(n not in (LOCK, RESULTS_RECORD) and not n.endswith(TMP_SUFFIX) for n in names)


def claim_results(out: Path, kind: str) -> None:
    """Record ``out`` as holding ``kind``'s results (a command's name: "a compare"), keeping
    the files an earlier ``kind`` recorded there; call it under the folder's lock once
    ``cli.out_lock`` has refused a folder with another command's results."""
    before, names = results_record(out)
    _write_record(out, kind, names if before == kind else [])


def record_results(out: Path, files: Iterable[Path]) -> None:
    """Add ``files`` (under ``out``, about to be written or just written) to its record, so
    that a command stopped before its end leaves none of them unrecorded; the files recorded
    before stay recorded, written or not yet."""
    kind, names = results_record(out, written=False)
    if kind is not None:
        _write_record(out, kind, [*names, *_relative(out, files)])


def refuse_unrecorded(out: Path, files: Iterable[Path], option: str = "--out") -> None:
    """A ConfigError unless each of ``files`` (under ``out``, about to be written) is missing
    or listed in ``out``'s record (of any kind, or an hdsim's before kinds): a file hdsim did
    not write there (a user's own ``summary.json``) is never replaced. Called before
    anything runs."""
    _, names = results_record(out, before_kinds=True)
    recorded = set(names)
    files = list(files)
    for path, name in zip(files, _relative(out, files), strict=True):
        if os.path.lexists(path) and name not in recorded:
            raise ConfigError(f"{option}: {out} holds a {name} that hdsim did not write there (no "
                              f"record of it), which these results would replace; move it or "
                              f"choose another {option}")


def _size(path: Path) -> int:
    """Bytes of a file, or of every file under a folder (links not followed)."""
    if not path.is_dir() or path.is_symlink():
        return path.lstat().st_size
    return sum((Path(root) / f).lstat().st_size for root, _, files in os.walk(path) for f in files)


def _bytes(n: int) -> str:
    return f"{n / 1e9:.2f} GB" if n >= 1e9 else f"{n / 1e6:.1f} MB" if n >= 1e6 else f"{n / 1e3:.0f} kB"


def disk_summary(out: Path) -> str:
    """What ``out`` holds on disk, in one line: the total, then its largest parts (a folder
    ends in /), the rest together."""
    parts = sorted(((_size(p), p.name + "/" * p.is_dir()) for p in out.iterdir()), reverse=True)
    total = sum(n for n, _ in parts)
    shown = [f"{name} {_bytes(n)}" for n, name in parts[:4]]
    if len(parts) > 4:
        shown.append(f"the rest {_bytes(sum(n for n, _ in parts[4:]))}")
    return f"{_bytes(total)} on disk ({', '.join(shown)})"


def replace_results(out: Path, files: Iterable[Path]) -> None:
    """Record ``files`` (under ``out``) as the results now in ``out``, after removing the
    files the record listed that are not among them: an earlier run's of the same command
    (``claim_results``), which would pass for these. Says so in one line. A file no record
    listed is never removed."""
    kind, names = results_record(out)
    now = set(_relative(out, files))
    stale = [out / name for name in names if name not in now]
    for path in stale:
        path.unlink(missing_ok=True)
        for folder in path.parents:                    # the folders that leaves empty
            if folder == out or any(folder.iterdir()):
                break
            folder.rmdir()
    if stale:
        shown = [str(p.relative_to(out)) for p in stale]
        print(f"removed {len(stale)} files an earlier run of {kind} left in {out} (not part of "
              f"these results): {short(', '.join(shown), 120)}", file=sys.stderr)
    _write_record(out, kind or "an hdsim command", sorted(now))


def _relative(out: Path, files: Iterable[Path]) -> list[str]:
    return [Path(os.path.relpath(f, out)).as_posix() for f in files]


def _write_record(out: Path, kind: str, names: list[str]) -> None:
    text = json.dumps({"kind": kind, "files": sorted(set(names))}, indent=0) + "\n"
    write_text(out / RESULTS_RECORD, text)


def narrowed(values: np.ndarray) -> np.ndarray:
    """``values`` (float64) as the smallest integer type that gives every one of them back bit
    for bit (an encoder count, a node count, a switch of 0 and 1), else as they are."""
    if values.dtype != np.float64 or not values.size or not np.isfinite(values).all():
        return values
    lo, hi = values.min(), values.max()
    for kind in (np.int8, np.int16, np.int32):
        if np.iinfo(kind).min <= lo and hi <= np.iinfo(kind).max:
            ints = values.astype(kind)
            same = np.array_equal(np.ascontiguousarray(ints.astype(np.float64)).view(np.int64),
                                  np.ascontiguousarray(values).view(np.int64))   # and no −0.0
            return ints if same else values
    return values


SERIES_TYPES = ("f8", "i1", "i2", "i4")    # what a stored series may be (``narrowed``)


def _numbers(values, dtype) -> pa.Array:
    """``values`` as an Arrow array of the NumPy ``dtype``, built on its buffer: ``pa.array``
    imports pandas (0.3 s of CPU in each process that writes a run) to ask whether its
    argument is a pandas object. The same array, so the same Parquet bytes."""
    v = np.ascontiguousarray(values, dtype=dtype)
    return pa.Array.from_buffers(pa.from_numpy_dtype(v.dtype), len(v), [None, pa.py_buffer(v)])


def _strings(values: Sequence[str]) -> pa.Array:
    """``values`` as an Arrow string array, built on its offsets and UTF-8 bytes (``_numbers``)."""
    data = [s.encode() for s in values]
    offsets = np.zeros(len(data) + 1, np.int32)
    np.cumsum([len(b) for b in data], out=offsets[1:])
    return pa.Array.from_buffers(pa.string(), len(data),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(b"".join(data))])


def timeseries_table(run: Run) -> pa.Table:
    """Long format: one row per sample and motor; a series of whole numbers as integers."""
    n = len(run.t_s)
    cols = {"t_s": np.tile(run.t_s, 2), "motor": np.repeat([1, 2], n).astype(np.int8)}
    for name, values in run.series.items():
        cols[name] = narrowed(np.concatenate([values[:, 0], values[:, 1]]))
    cols["loop_gap_m"] = np.tile(run.loop_gap_m, 2)
    return pa.table({name: _numbers(v, v.dtype) for name, v in cols.items()})


def write_timeseries(table: pa.Table, path: Path) -> None:
    """Parquet, zstd; floats byte-split (the bytes of one rank together, which compress),
    only the few-valued integer columns dictionary-coded (docs/PERFORMANCE.md, "What a
    compare leaves on disk")."""
    floats = [f.name for f in table.schema if pa.types.is_floating(f.type)]
    pq.write_table(table, path, compression="zstd", use_byte_stream_split=floats,
                   use_dictionary=[f.name for f in table.schema if f.name not in floats])


def read_timeseries(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """t_s, the series ((samples, 2) each, float64) and loop_gap_m of a timeseries.parquet as
    ``timeseries_table`` writes it; anything else raises ValueError saying what."""
    table = pq.read_table(path)
    names = ["t_s", "motor", *SERIES, "loop_gap_m"]
    if table.column_names != names or table.num_rows % 2:
        raise ValueError(f"{path.name}: columns or rows not as written")
    n = table.num_rows // 2
    cols = {name: table[name].to_numpy() for name in names}
    for name, v in cols.items():
        allowed = SERIES_TYPES if name in SERIES else ("i1",) if name == "motor" else ("f8",)
        if v.dtype.str[1:] not in allowed:
            raise ValueError(f"{path.name}: {name} is {v.dtype}, not as written")
    halves = {name: (cols[name][:n], cols[name][n:]) for name in ("t_s", "loop_gap_m")}
    if not (np.array_equal(cols["motor"], np.repeat(np.array([1, 2], np.int8), n))
            and all(np.array_equal(a, b, equal_nan=True) for a, b in halves.values())):
        raise ValueError(f"{path.name}: motors or times not as written")
    series = {name: np.stack([cols[name][:n], cols[name][n:]], 1).astype(np.float64) for name in SERIES}
    return halves["t_s"][0].copy(), series, halves["loop_gap_m"][0].copy()


def events_table(run: Run) -> pa.Table:
    rows = [(motor + 1, *ev) for motor, evs in enumerate(run.events) for ev in evs]
    names = ("motor",) + EVENT_FIELDS
    columns = list(zip(*rows, strict=True)) if rows else [[] for _ in names]
    types = [np.int8, np.float64, np.int32, np.int8, np.float64, np.int16, str]
    return pa.table({n: _strings(c) if t is str else _numbers(c, t)
                     for n, c, t in zip(names, columns, types, strict=True)})


def summary(run: Run) -> dict:
    return {
        "controller": run.controller,
        "seed": run.seed,
        "duration_s": run.duration,
        "diverged": run.diverged is not None,
        "diverged_reason": run.diverged,
        "interrupted": run.interrupted,
        "motors": [motor_metrics(run, m) for m in (1, 2)],
    }


def write_run(run: Run, out: Path, with_config: bool = True) -> None:
    """timeseries.parquet, events.parquet, summary.json (and config.yaml) under ``out``."""
    atomic_write(out / "timeseries.parquet", lambda p: write_timeseries(timeseries_table(run), p))
    atomic_write(out / "events.parquet", lambda p: pq.write_table(events_table(run), p))
    write_text(out / "summary.json", json.dumps(_finite(summary(run)), indent=2) + "\n")
    if with_config:
        write_text(out / "config.yaml", config_yaml(run.config))


def config_yaml(config: Config) -> str:
    """A run's config.yaml: every value it used."""
    return yaml.safe_dump(config.as_dict(), sort_keys=False)


def _finite(obj):
    """JSON has no NaN: write null instead."""
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_finite(v) for v in obj]
    return obj


# -- a whole Run as data (the cache's run.npz) ------------------------------------------------
# name → (dtype or dtypes, shape); a letter is a length that must agree wherever it appears
_SAMPLES = {"t_s": ("f8", ("n",)), "loop_gap_m": ("f8", ("n",)),
            **{f"series.{name}": (SERIES_TYPES, ("n", 2)) for name in SERIES}}
_ARRAYS = {"arm_t_s": ("f8", ("a",)), "arm_xyz_m": ("f8", ("a", len(ARM_BODIES), 3)),
           "reference_tip_m": ("f8", ("a", 3))}
_NETWORK_ARRAYS = {"node_position_deg": ("f8", ("i",)), "node_level": ("i8", ("i",)),
                   "snap_t_s": ("f8", ("k",)), "snap_active": ("b1", ("k", 2, "i")),
                   "snap_weights": ("f8", ("k", 2, "i")), "snap_c0": ("f8", ("k", 2)),
                   "estimate_q_rad": ("f8", (2, "g")), "estimate_f_hat_V": ("f8", (2, "g")),
                   "estimate_f_true_V": ("f8", (2, "g")), "estimate_t_s": ("f8", ("e",)),
                   "estimate_V": ("f8", ("e", 2, "g"))}
_EVENT_TYPES = (float, int, int, float, int, str)        # the fields of EVENT_FIELDS


def write_run_data(run: Run, path: Path, samples: bool = True) -> None:
    """``run`` as one .npz of plain arrays (no object arrays: nothing that loading could
    execute) and its few other values as JSON inside it; ``read_run_data`` reads it back.
    Without ``samples``, not its time series (t_s, series, loop_gap_m): they are in the
    run's timeseries.parquet, to be read from there."""
    meta = {"diverged": run.diverged, "status": int(run.status), "interrupted": run.interrupted,
            "events": run.events}
    # UTF-8 bytes, not a numpy str scalar: that holds 4 bytes a character and refuses a text
    # past 2**31 bytes, which a run logging millions of node events (Sanner's grid) reaches
    text = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    arrays = {"meta": text, "arm_t_s": run.arm_t_s,
              "arm_xyz_m": run.arm_xyz_m, "reference_tip_m": run.reference_tip_m}
    if samples:
        arrays |= {"t_s": run.t_s, "loop_gap_m": run.loop_gap_m,
                   **{f"series.{k}": narrowed(v) for k, v in run.series.items()}}
    if run.node_position_deg is not None:
        k, n = len(run.snapshots), len(run.node_position_deg)
        snap = {f: np.array([sn[f] for sn in run.snapshots]) for f in ("active", "weights", "c0")}
        est = {f: np.array([e[f] for e in run.final_estimates]) for f in ("q_rad", "f_hat_V", "f_true_V")}
        grid = est["q_rad"].shape[-1]
        arrays |= {"node_position_deg": run.node_position_deg, "node_level": run.node_level,
                   "snap_t_s": np.array([sn["t_s"] for sn in run.snapshots], float).reshape(k),
                   "snap_active": snap["active"].reshape(k, 2, n),
                   "snap_weights": snap["weights"].reshape(k, 2, n),
                   "snap_c0": snap["c0"].reshape(k, 2),
                   **{f"estimate_{f}": v for f, v in est.items()},
                   "estimate_t_s": run.estimate_t_s,
                   "estimate_V": run.estimate_V.reshape(len(run.estimate_t_s), 2, grid)}

    def save(tmp: Path) -> None:
        with tmp.open("wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, save)


def read_run_data(path: Path, config: Config, controller: str,
                  timeseries: Path | None = None) -> Run:
    """The Run ``write_run_data`` stored in ``path`` for ``controller`` on ``config``, its time
    series from ``timeseries`` (the run's timeseries.parquet) if stored without them. Anything
    but what it writes (another member, a compressed one, an object array, a wrong dtype,
    shape or value) raises ValueError saying what: the file is read as data, never run."""
    with zipfile.ZipFile(path) as z:                    # what np.savez writes: stored .npy files
        infos = z.infolist()
        if any(i.compress_type != zipfile.ZIP_STORED for i in infos) or \
                sum(i.file_size for i in infos) > path.stat().st_size:
            raise ValueError("run.npz: not as written (compressed members)")
    with np.load(path, allow_pickle=False) as npz:
        names = set(npz.files)
        spec = dict(_ARRAYS) | (_SAMPLES if timeseries is None else {})
        if "node_position_deg" in names:
            spec |= _NETWORK_ARRAYS
        if names != {"meta", *spec}:
            raise ValueError(f"run.npz: unexpected arrays {short(sorted(names ^ {'meta', *spec}))}")
        a = {name: npz[name] for name in names}        # allow_pickle=False: no object arrays
    if timeseries is None:
        t_s, series, gap = a["t_s"], {n: a[f"series.{n}"].astype(np.float64) for n in SERIES}, a["loop_gap_m"]
    else:
        t_s, series, gap = read_timeseries(timeseries)
        a |= {"t_s": t_s, "loop_gap_m": gap, **{f"series.{n}": v for n, v in series.items()}}
        spec |= _SAMPLES
    _check_shapes(a, spec)
    meta = _meta(a["meta"])
    run = Run(controller=controller, seed=config.sim.seed, config=config, t_s=t_s,
              series=series, loop_gap_m=gap,
              events=meta["events"], arm_t_s=a["arm_t_s"], arm_xyz_m=a["arm_xyz_m"],
              reference_tip_m=a["reference_tip_m"], diverged=meta["diverged"],
              status=Status(meta["status"]), interrupted=meta["interrupted"])
    if "node_position_deg" in names:
        run.node_position_deg, run.node_level = a["node_position_deg"], a["node_level"]
        run.snapshots = [{"t_s": float(t), "active": a["snap_active"][i], "weights":
                          a["snap_weights"][i], "c0": a["snap_c0"][i]}
                         for i, t in enumerate(a["snap_t_s"])]
        run.final_estimates = [{f: a[f"estimate_{f}"][j] for f in ("q_rad", "f_hat_V", "f_true_V")}
                               for j in range(2)]
        run.estimate_t_s, run.estimate_V = a["estimate_t_s"], a["estimate_V"]
    return run


def _check_shapes(arrays: dict[str, np.ndarray], spec: dict[str, tuple[str, tuple]]) -> None:
    """Every array of ``spec`` has its dtype and shape, and each letter of the shapes one
    length throughout; else ValueError naming the array."""
    lengths: dict[str, int] = {}
    for name, (dtypes, shape) in spec.items():
        v = arrays[name]
        fits = v.dtype in [np.dtype(d) for d in np.atleast_1d(dtypes)] and v.ndim == len(shape)
        for dim, n in zip(shape, v.shape, strict=False):
            fits = fits and (lengths.setdefault(dim, n) if isinstance(dim, str) else dim) == n
        if not fits:
            raise ValueError(f"run.npz: {name} is {v.dtype} {v.shape}, not as written")


def _typed(value, kind: type) -> bool:
    if isinstance(value, bool):
        return False
    return isinstance(value, (int, float)) if kind is float else isinstance(value, kind)


def _meta(array: np.ndarray) -> dict:
    """The JSON part of run.npz, checked: why the run stopped, whether it was interrupted,
    and each motor's network events as rows of EVENT_FIELDS."""
    if array.dtype != np.uint8 or array.ndim != 1:
        raise ValueError("run.npz: meta is not text")
    meta = json.loads(array.tobytes().decode())         # UnicodeDecodeError is a ValueError
    if not (isinstance(meta, dict) and set(meta) == {"diverged", "status", "interrupted", "events"}
            and isinstance(meta["diverged"], (str, type(None)))
            and type(meta["status"]) is int and meta["status"] in set(Status)
            and (meta["status"] == Status.ENDED) == (meta["diverged"] is None)
            and isinstance(meta["interrupted"], bool)
            and isinstance(meta["events"], list) and len(meta["events"]) == 2
            and all(isinstance(motor, list) for motor in meta["events"])):
        raise ValueError("run.npz: meta is not as written")
    events = []
    for motor in meta["events"]:
        for row in motor:
            if not (isinstance(row, list) and len(row) == len(EVENT_FIELDS) and row[-1] in REASONS
                    and all(_typed(v, t) for v, t in zip(row, _EVENT_TYPES, strict=True))):
                raise ValueError(f"run.npz: an event is not as written ({short(row)})")
        events.append([tuple(t(v) for v, t in zip(row, _EVENT_TYPES, strict=True)) for row in motor])
    meta["events"] = events
    return meta
