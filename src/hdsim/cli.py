"""Command-line plumbing shared by ``python -m hdsim`` and the experiments: argument
checks before anything is simulated, one-line errors with exit code 2."""

from __future__ import annotations

import argparse
import fcntl
import importlib
import logging
import os
import socket
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from contextlib import contextmanager
from pathlib import Path

from hdsim import signals
from hdsim.params import ConfigError, short
from hdsim.registry import UnknownNameError
from hdsim.sim.batch import SCHEDULER_TIMEOUT_S

EXIT_USAGE = 2


class UsageError(Exception):
    """A bad command-line value; printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    """argparse's parser with the description printed as written (a one-line summary, the
    synopsis, then paragraphs: a command's docstring) and its errors as UsageError. Every
    number option keeps the text it was given (``given``), every path option is a
    ``TypedPath``: messages show them as the user typed them."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        super().__init__(*args, **kwargs)
        self.texts: dict[str, str] = {}

    def error(self, message: str):  # argparse's own errors: one line, exit 2
        raise UsageError(message)

    def add_argument(self, *args, **kwargs):
        if kwargs.get("type") is Path:         # every path option: "" is not the current folder
            kwargs["type"] = path_value
        action = super().add_argument(*args, **kwargs)
        if action.type in (int, float):
            action.type = _text_kept(action.type, action.dest, self.texts)
        return action

    def parse_known_args(self, args=None, namespace=None):
        self.texts.clear()
        namespace, rest = super().parse_known_args(args, namespace)
        namespace.texts_given = dict(self.texts)
        return namespace, rest


def _text_kept(convert: Callable[[str], object], dest: str, texts: dict[str, str]):
    """``convert`` (int, float) that records the text it converted under ``dest``."""
    def value(text: str):
        converted = convert(text)
        texts[dest] = text
        return converted

    value.__name__ = convert.__name__            # argparse's "invalid float value: 'x'"
    return value


def given(args: argparse.Namespace, dest: str) -> str:
    """Option ``dest``'s value as the user typed it (``1e9``, not ``1000000000.0``); a default
    as Python writes it."""
    return getattr(args, "texts_given", {}).get(dest, str(getattr(args, dest)))


class TypedPath(type(Path())):
    """A path given on the command line: a Path whose ``str`` is the text typed (``./x.yaml``
    stays so in every message, where a Path says ``x.yaml``); paths made from it are plain."""

    typed = ""

    def __str__(self) -> str:
        return self.typed or super().__str__()


def path_value(text: str) -> Path:
    """A path typed on the command line, as a ``TypedPath``; an empty one (``--out ""``) is
    refused, not read as the current folder."""
    if not text.strip():
        raise argparse.ArgumentTypeError(f"expected a path, got {text!r}")
    path = TypedPath(text)
    path.typed = text
    return path


def add_common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="YAML file overriding the defaults")
    parser.add_argument("--duration", type=float, help="simulated seconds (default 120)")
    parser.add_argument("--out", type=Path, help="output folder")
    parser.add_argument("--rerun", default="save",
                        help="off | save | spawn | connect[=URL] (default save)")


def add_batch(parser: argparse.ArgumentParser) -> None:
    """The options of every command that runs a batch: where its runs execute."""
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes of the local dask cluster (default: one per core)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on an existing dask cluster instead (its --workers then unused)")


def check_duration(args) -> None:
    """--duration, if given, in (0, 3600] s; else a UsageError with the text typed."""
    if args.duration is not None and not 0 < args.duration <= 3600:
        raise UsageError(f"--duration: expected seconds in (0, 3600], got {given(args, 'duration')}")


def check_duration_out(args) -> None:
    check_duration(args)
    if args.out is not None:
        check_writable(args.out)


def duration_override(args) -> dict:
    """--duration as a sim section's override ({} if not given)."""
    return {} if args.duration is None else {"duration": args.duration}


# the checkout's own folders (tests/test_ownership.py holds them to what git keeps there)
CHECKOUT_FOLDERS = (".ci", ".git", "bench", "docs", "examples", "experiments", "models", "src",
                    "tests", "tools")


def hdsims_own_folders() -> list[tuple[Path, str]]:
    """(folder, what it is) of every folder whose files are hdsim's own or its Python's, in
    which no --out may lie: the package, the installed packages beside it, the checkout's
    source and the compiled kernels' caches."""
    import sysconfig

    from hdsim import PACKAGE, REPO_ROOT
    from hdsim.kernel_cache import cache_roots

    owned = [(PACKAGE, "hdsim's package"),
             *((Path(sysconfig.get_paths()[k]), "the installed packages") for k in ("purelib", "platlib"))]
    if REPO_ROOT is not None:
        owned += [(REPO_ROOT / name, "the checkout's source") for name in CHECKOUT_FOLDERS]
    kernels = [*cache_roots(REPO_ROOT), *([Path(os.environ["NUMBA_CACHE_DIR"])]
                                          if os.environ.get("NUMBA_CACHE_DIR") else [])]
    return owned + [(folder, "the compiled kernels' cache") for folder in kernels]


def check_place(out: Path) -> None:
    """``out`` is not ``/``, nor the checkout's top folder, nor in one of
    ``hdsims_own_folders`` (symlinks and ``..`` resolved); else a UsageError, before anything
    is made. (A run cache, ``cache/`` of a results folder: ``_check_not_inside_results``.)"""
    from hdsim import REPO_ROOT

    real = Path(os.path.realpath(out))
    if real == Path(real.anchor):
        raise UsageError(f"--out: {out} is the top of the file system; choose a folder of its own")
    if REPO_ROOT is not None and real == Path(os.path.realpath(REPO_ROOT)):
        raise UsageError(f"--out: {out} is the top of hdsim's checkout; choose a folder of its own "
                         "(results/… is where results go)")
    for folder, what in hdsims_own_folders():
        place = Path(os.path.realpath(folder))
        if real == place or place in real.parents:
            raise UsageError(f"--out: {out} is inside {what} ({folder}), which no command writes "
                             "into; choose another --out")


def check_writable(out: Path, *inside: str) -> None:
    """``out`` (and ``out/f`` for each folder name f of ``inside``: cache, runs, …) is a
    place for results (``check_place``) and is, or can be made, a folder this process can
    write: checked before anything is simulated, by making (and removing) a folder where
    the first missing part would go, so that a later error leaves nothing."""
    check_place(out)
    here = Path(os.path.abspath(out))
    while True:
        try:
            is_dir = stat.S_ISDIR(os.stat(here).st_mode)
            break
        except (FileNotFoundError, NotADirectoryError):
            here = here.parent
        except OSError as exc:                     # a symlink loop, a name too long, …
            raise UsageError(f"--out: {out}: {exc.strerror}") from None
    if not is_dir:
        raise UsageError(f"--out: {out} cannot be a folder ({here} is a file)")
    if not os.access(here, os.W_OK | os.X_OK):
        raise UsageError(f"--out: {out} is not writable ({here} is read-only)")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".hdsim-check-", dir=here))
    except OSError as exc:                         # /proc, a full disk, …
        raise UsageError(f"--out: {out} cannot be made ({exc.strerror} in {here})") from None
    for folder in inside:                          # after out itself: the error names what was typed
        check_writable(out / folder)


def check_kept(given: Path | None, written: Path, text: str) -> None:
    """The --config file ``given`` is not ``written``, the config.yaml an experiment writes
    into --out, unless that would write the text it holds: a user's file is never replaced."""
    try:
        if given is None or not os.path.samefile(given, written) or written.read_text() == text:
            return
    except OSError:                                # no written file yet: nothing to replace
        return
    raise UsageError(f"--out: {written} is the --config file, which this run would replace with "
                     "every value it used; give a copy of it or another --out")


@contextmanager
def out_lock(out: Path, what: str, files: Iterable[Path]):
    """Hold ``out/.lock`` while the command ``what`` ("a compare") writes there: a second one
    into the same folder stops at once with one line (exit code 2) instead of computing
    everything twice. The lock is the kernel's (flock): it goes with the process, even a
    killed one. A folder another command's results live in (``out`` holds them, or a folder
    above it lists files under it) is refused in one line, and ``out`` is recorded as
    ``what``'s (``sim.io.claim_results``). ``.lock`` is opened without following a symlink
    (one hdsim did not make is refused). ``files``, every file the block may write (each
    command's ``result_files``), may replace none that no record lists
    (``sim.io.refuse_unrecorded``), and are recorded before the block runs, so that a command
    stopped half-way leaves none of its files unrecorded. A block that raises before it wrote
    anything, or a refusal, leaves no folder this call made (nor its .lock)."""
    from hdsim.sim.io import (
        LOCK,
        RESULTS_RECORD,
        check_record,
        claim_results,
        make_folders,
        record_results,
        refuse_unrecorded,
        remove_folders,
    )

    files = list(files)
    _check_not_inside_results(out)
    made: list[Path] = []
    emptied = True                       # until the block has run: a refusal removes them
    claimed = False
    try:
        made = make_folders(out)
        out_made = bool(made) and os.path.samestat(os.stat(made[0]), os.stat(out))
        lock_made = not os.path.lexists(out / LOCK)
        with _open_lock(out, LOCK) as f:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                f.seek(0)
                holder = f.read(200).strip() or "another process"
                raise UsageError(f"--out: {out} is in use by {holder}; wait for it or choose "
                                 "another --out") from None
            try:
                check_record(out)
                _check_kind(out, what)
                refuse_unrecorded(out, files)
                f.seek(0)
                f.truncate()
                f.write(f"{what} (pid {os.getpid()})\n")
                f.flush()
                claim_results(out, what)
                record_results(out, files)
                claimed = True
                emptied = False
                try:
                    yield
                except BaseException:
                    emptied = out_made and set(os.listdir(out)) <= {LOCK, RESULTS_RECORD}
                    raise
            finally:
                if emptied and out_made:                      # while held: no one else has it
                    for name in (RESULTS_RECORD, LOCK):
                        (out / name).unlink(missing_ok=True)
                elif emptied and lock_made and not claimed:   # made and held here: a refusal
                    (out / LOCK).unlink(missing_ok=True)
                fcntl.flock(f, fcntl.LOCK_UN)
    finally:
        if emptied:
            remove_folders(made)


@contextmanager
def _open_lock(out: Path, name: str):
    """``out/name`` opened to read and write, made if missing, never through a symlink (nor
    a FIFO, a device or a folder): a UsageError says so."""
    path = out / name
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC,
                     0o644)
    except OSError as exc:
        if os.path.islink(path):
            raise UsageError(f"--out: {path} is a symbolic link, which hdsim does not write "
                             "through; remove it or choose another --out") from None
        raise UsageError(f"--out: {path} cannot be opened ({exc.strerror})") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):
        os.close(fd)
        raise UsageError(f"--out: {path} is not a regular file; remove it or choose another --out")
    os.set_blocking(fd, True)
    with os.fdopen(fd, "r+") as f:
        yield f


def _check_kind(out: Path, what: str) -> None:
    """``out`` holds no results of another command than ``what``."""
    from hdsim.sim.io import holds_results, results_record

    kind, _ = results_record(out)
    if kind is not None and kind != what and holds_results(out):
        raise UsageError(f"--out: {out} holds {kind}'s results, which {what} would remove or "
                         "mix with its own; choose another --out")


def _check_not_inside_results(out: Path) -> None:
    """``out`` lies in no folder of the results of a folder above it: none of their files
    is under the folder of that results folder's that ``out`` is in (its ``runs/``,
    ``figures/``), nor is it the run cache (``cache/``)."""
    from hdsim.sim.io import results_record

    here = Path(os.path.abspath(out))
    for folder in here.parents:
        kind, names = results_record(folder)
        top = here.relative_to(folder).parts[0] + "/"
        if kind is not None and top == "cache/":
            raise UsageError(f"--out: {out} is in the run cache of {folder}, which holds {kind}'s "
                             "results; choose another --out")
        if any(n.startswith(top) for n in names):
            raise UsageError(f"--out: {out} is inside {folder}, which holds {kind}'s results; "
                             "choose another --out")


MAX_WORKERS = 512      # local worker processes: each imports hdsim (about 200 MB)


def check_workers(args: argparse.Namespace) -> int:
    """--workers N (1 <= N <= MAX_WORKERS); none given: one per core."""
    if args.workers is None:
        return os.cpu_count() or 1
    return check_count(args, "workers", 1, MAX_WORKERS)


def check_count(args: argparse.Namespace, option: str, lo: int, hi: int) -> int:
    """--option N, a whole number in [lo, hi]; else a UsageError naming it and the text typed."""
    value = getattr(args, option)
    if not lo <= value <= hi:
        raise UsageError(f"--{option}: expected a whole number in [{lo}, {hi}], "
                         f"got {given(args, option)}")
    return value


def require_extra(module: str, extra: str, what: str) -> None:
    """``module`` of hdsim's optional ``extra`` can be imported; else a UsageError naming the
    install command."""
    try:
        importlib.import_module(module)
    except ImportError:
        raise UsageError(f"{what} needs {module}: pip install \"hdsim[{extra}]\" (\".[{extra}]\" in "
                         "the checkout)") from None


def check_scheduler(address: str | None) -> None:
    """A dask scheduler answers at ``address`` (tcp://HOST:PORT) within SCHEDULER_TIMEOUT_S:
    it accepts the connection, and answers Dask's handshake and an ``identity`` request as a
    scheduler (a web server or a socket that never answers does not)."""
    if address is None:
        return
    host, sep, port = address.removeprefix("tcp://").rpartition(":")
    if not sep or not host or not port.isdigit() or "://" in host:
        raise UsageError(f"--scheduler {address}: expected tcp://HOST:PORT")
    deadline = time.monotonic() + SCHEDULER_TIMEOUT_S
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=SCHEDULER_TIMEOUT_S).close()
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc) or "timed out"
        raise UsageError(f"--scheduler {address}: cannot connect ({reason})") from None
    identity = _identity(f"tcp://{host}:{port}", deadline)
    if identity.get("type") != "Scheduler":
        raise UsageError(f"--scheduler {address}: accepts connections but is not a Dask "
                         f"scheduler (no scheduler's answer within {SCHEDULER_TIMEOUT_S:g} s)")
    if not identity.get("n_workers"):
        print(f"--scheduler {address}: no workers yet; the runs wait for one", file=sys.stderr)


def check_batch(args: argparse.Namespace, name: str, *inside: str) -> tuple[int, Path]:
    """A batch command's ``--workers``, ``--out`` (default results/<name>, with the folders
    ``inside`` it) and ``--scheduler``, checked in that order: (workers, out)."""
    workers = check_workers(args)
    out = args.out or Path("results") / name
    check_writable(out, *inside)
    check_scheduler(args.scheduler)
    return workers, out


def _identity(address: str, deadline: float) -> dict:
    """What a Dask server at ``address`` says it is (``type``, ``n_workers``, …), or {}: no
    Dask answer by ``deadline`` (time.monotonic; the handshake and the request together)."""
    import asyncio

    from distributed.comm import connect

    timeout_s = max(0.1, deadline - time.monotonic())

    async def ask():
        comm = await connect(address, timeout=timeout_s)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(ask(), timeout_s))
    except Exception:                     # timed out, closed, or not Dask's framing
        return {}
    return reply if isinstance(reply, dict) else {}


def parse_methods(text: str) -> list[str]:
    """--methods a,b,…: known controller names, each once; a message names the option and
    the name as typed."""
    methods = [m.strip() for m in text.split(",")]
    if not any(methods):
        raise UsageError("--methods: expected at least one controller name")
    if not all(methods):
        raise UsageError(f"--methods {text}: an empty name between commas")
    from hdsim.catalog import check_controller

    for m in methods:
        try:
            check_controller(m)
        except (ConfigError, UnknownNameError) as exc:
            raise UsageError(f"--methods: {exc}") from None
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise UsageError(f"--methods: {', '.join(twice)} given more than once (each method runs once)")
    return methods


RERUN_MODES = ("off", "save", "spawn", "connect")


def check_common(args) -> tuple[str, str | None]:
    """--duration and --out, then the --rerun mode and URL: ``off|save|spawn|connect[=URL]``
    → (mode, url), read here without importing rerun (0.4 s of CPU a --rerun off command
    does not use)."""
    check_duration_out(args)
    mode, _, url = args.rerun.partition("=")
    if mode not in RERUN_MODES or (url and mode != "connect"):
        raise UsageError(f"--rerun: expected one of off, save, spawn, connect[=URL]; got {args.rerun!r}")
    return mode, (url or None)


def experiment_section(data: dict, name: str, allowed: set[str]) -> dict:
    """Pop an experiment's own section (``compare:``, ``sweep:`` …) off a config mapping."""
    section = data.pop(name, {}) or {}
    if not isinstance(section, dict):
        raise ConfigError(f"config key '{name}': expected a mapping")
    unknown = sorted(set(section) - allowed)
    if unknown:
        raise ConfigError(f"config key '{name}.{unknown[0]}': unknown; "
                          f"choices: {', '.join(sorted(allowed))}")
    return section


def section_methods(section: dict, name: str, default: list[str]) -> list[str]:
    methods = section.get("methods", default)
    if not isinstance(methods, list) or not methods or not all(isinstance(m, str) for m in methods):
        raise ConfigError(f"config key '{name}.methods': expected a list of controller names")
    from hdsim.catalog import check_controller

    for m in methods:
        try:
            check_controller(m)
        except (ConfigError, UnknownNameError) as exc:
            raise ConfigError(f"config key '{name}.methods': {exc}") from None
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise ConfigError(f"config key '{name}.methods': {', '.join(twice)} given more than once")
    return methods


MAX_SEEDS = 1000


def section_seeds(section: dict, name: str) -> int:
    seeds = section.get("seeds", 1)
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= MAX_SEEDS:
        raise ConfigError(f"config key '{name}.seeds': expected a whole number in [1, {MAX_SEEDS}], "
                          f"got {short(seeds)}")
    return seeds


def main_guard(body: Callable[[], int]) -> int:
    """Run ``body``; a configuration or usage problem, or the system's refusal to read or
    write a file (a full disk), prints one line and returns 2; Ctrl-C
    or SIGTERM stops it within signals.STOP_S with every finished file whole (they are
    written atomically), exit code 130."""
    previous_fd = signals.install()
    try:
        return body()
    except (ConfigError, UsageError, UnknownNameError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        pass
    except Exception as exc:
        if signals.signalled():
            pass   # the interrupt surfaced as another error (numba stopped in the middle of a compile)
        elif isinstance(exc, OSError) and exc.errno is not None:   # a full disk, a name too long, …
            where = f"{exc.filename}: " if exc.filename else ""
            print(f"error: {where}{exc.strerror or os.strerror(exc.errno)}", file=sys.stderr)
            return EXIT_USAGE
        else:
            raise
    finally:
        signals.uninstall(previous_fd)
    signals.kill_children()
    logging.getLogger("distributed").setLevel(logging.CRITICAL)   # its clients' complaints, at exit,
    print("interrupted: finished runs are kept, nothing half-written",   # of the workers killed
          file=sys.stderr, flush=True)
    signals.said()
    return signals.EXIT_INTERRUPTED
