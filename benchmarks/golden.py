"""Golden snapshots of xphd's command line: take one before a change, one after, compare.

Usage (the package snapshotted is the one on PYTHONPATH; the studies are this checkout's
studies/, or --studies DIR; run from any folder)::

    PYTHONPATH=src python benchmarks/golden.py snapshot --out /work/golden/before
    PYTHONPATH=/work/main/src python benchmarks/golden.py snapshot --out /work/golden/after
    python benchmarks/golden.py compare /work/golden/before /work/golden/after

``snapshot`` runs, in one process and through the public ``xphd.cli.main(argv)`` only,
every shipped study (``studies/*.toml``, ``studies/fronts/*.toml``, copied into a
temporary folder) through run, recommend, sensitivity, fit, a tiny sweep and its queries
(pareto for the fronts), plus ``standards`` and ``init``, and a refusal matrix
(permeability law x Forchheimer coefficient x impactor shape x command) on small study
variants written from the shipped shape studies. Budgets are tiny and seeds fixed
(``--jobs 1``, the studies' own ``[search] seed``, ``--seed`` for sensitivity); progress
bars are off (``--quiet``; tqdm is disabled anyway on a captured stream).

Each case is a folder ``DIR/<case>/`` holding ``argv.txt``, ``stdout.txt``,
``stderr.txt``, ``rc.txt`` and ``files/``: every file the command created or changed,
text files normalised, PNGs as their pixel size, netCDF/HDF5 files as a summary of their
variables (dims, attrs, values to 12 significant digits). ``DIR/index.txt`` lists every
case with its exit status and first stderr line, ``DIR/matrix.md`` the refusal matrix.

Normalised away (volatile, never results): ISO timestamps, elapsed seconds ("4.97 s")
and rates ("374 points/s"), the temporary folder (``<TMP>``), xphd's version, the host
name, UUIDs and thread ids of optuna's journal and artifacts, the first-run compile
notice (it depends on Numba's cache; an unrecorded warm-up run loads the kernels first),
JSON timing fields (keys ending in "seconds", ``_TIMING_KEYS``) and the sha256 values of
xphd's manifest (they hash raw bytes: PNGs, timestamps). Numbers of results are never
touched. numpy's and Python's global generators are seeded before every case: SALib's
``sobol.analyze`` reads ``seed=0`` as no seed and bootstraps from numpy's global
generator, so ``recommend`` (seed 0) and ``sensitivity --seed 0`` print other confidence
intervals at every run otherwise.

To snapshot another checkout without writing into it, point PYTHONPATH at its src and
keep its caches out: ``PYTHONDONTWRITEBYTECODE=1 NUMBA_CACHE_DIR=$(mktemp -d)``.
One snapshot: about 260 s (200 s CPU) on the 2-core machine, 211 cases, 14 MB.

``compare A B`` prints a unified diff of every differing file and lists the cases only in
one of them; exit status 0 when identical, 1 when not.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import hashlib
import io
import json
import math
import os
import re
import shutil
import socket
import struct
import sys
import tempfile
import time
import tomllib
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
RUN_TRIALS = 40          # run --trials for the shipped studies
MATRIX_TRIALS = 8        # trials of the refusal matrix's searches
PARETO_POINTS = "5"
PARETO_TRIALS = "20"
SENS_SAMPLES = "64"
SENS_SEED = "7"
SWEEP_POINTS = 3         # per design variable of the tiny sweeps

# ---------------------------------------------------------------------------------------
# Minimal TOML writer (study variants; tomllib only reads)


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and not math.isfinite(value):
            return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}"
                                for k, v in value.items()) + " }"
    raise TypeError(f"cannot write {value!r} to TOML")


def _toml_key(key):
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def dump_toml(data):
    lines = []
    tables = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            tables.append((key, value))
        else:
            lines.append(f"{_toml_key(key)} = {_toml_value(value)}")
    for key, value in tables:
        if isinstance(value, dict):
            lines.append(f"\n[{_toml_key(key)}]")
            for k, v in value.items():
                lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        else:
            for item in value:
                lines.append(f"\n[[{_toml_key(key)}]]")
                for k, v in item.items():
                    lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------
# Normalisation

# JSON keys of wall-clock values (and every key ending in "seconds": search_seconds,
# polish_seconds, sampling_seconds, model_seconds, analysis_seconds, seconds)
_TIMING_KEYS = {"elapsed", "elapsed_s", "time_s", "created", "created_at", "timestamp",
                "written_at", "date"}
_ISO = re.compile(r"\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}(:\d{2}(\.\d+)?)?(Z|[+-]\d{2}:?\d{2})?")
_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")
_SECONDS = re.compile(r"(?<![\w.])\d+(\.\d+)?(e[+-]?\d+)? s(?=[\s,;:)\]]|\.(?!\d)|$)")
_JSON_SECONDS = re.compile(r'("\w*seconds"\s*:\s*)-?\d+(\.\d+)?([eE][+-]?\d+)?')
_RATE = re.compile(r"(?<![\w.])[\d.,]+(?:e[+-]?\d+)? ?((?:[kMG] ?)?(?:points|trials|runs|designs|samples))/s\b")
_FIRST_RUN = re.compile(r"^xphd: first run: compiling.*$\n?", re.M)


class Normaliser:
    def __init__(self, tmp: Path):
        self.tmp = [str(tmp), os.path.realpath(tmp)]
        import xphd

        self.version = getattr(xphd, "__version__", None)
        self.host = socket.gethostname()

    def text(self, text: str) -> str:
        text = _FIRST_RUN.sub("", text)
        for t in sorted(set(self.tmp), key=len, reverse=True):
            text = text.replace(t, "<TMP>")
        text = _ISO.sub("<TIME>", text)
        text = _UUID.sub("<UUID>", text)
        text = re.sub(r"<UUID>-\d+", "<UUID>-<TID>", text)
        text = _SECONDS.sub("<T> s", text)
        text = _JSON_SECONDS.sub(r'\1"<TIMING>"', text)  # printed JSON (--format json)
        text = _RATE.sub(r"<RATE> \1/s", text)
        if self.version:
            text = re.sub(rf"(?<![\w.]){re.escape(self.version)}(?![\w.])", "<VERSION>", text)
        if self.host and len(self.host) > 3:
            text = text.replace(self.host, "<HOST>")
        text = re.sub(r"\bpid \d+", "pid <PID>", text)
        text = re.sub(r'"pid": \d+', '"pid": "<PID>"', text)
        return text

    def json_obj(self, obj, key=None):
        timing = isinstance(key, str) and (key in _TIMING_KEYS or key.endswith("seconds"))
        if timing and not isinstance(obj, (dict, list)):
            return "<TIMING>"
        if isinstance(obj, dict):
            return {k: self.json_obj(v, k) for k, v in obj.items()}
        if isinstance(obj, list):
            return [self.json_obj(v) for v in obj]
        if isinstance(obj, str):
            return self.text(obj)
        return obj


def _png_size(data: bytes):
    if data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR":
        return struct.unpack(">II", data[16:24])
    return None


def _sig12(x):
    try:
        f = float(x)
    except (TypeError, ValueError):
        return str(x)
    if not math.isfinite(f):
        return str(f)
    return float(f"{f:.12g}")


def _summarise_dataset(path: Path, norm: Normaliser) -> str:
    """Variables, dims, attrs and values to 12 significant digits of a netCDF/HDF5 file."""
    import numpy as np

    def attr(v):
        if isinstance(v, bytes):
            v = v.decode("utf-8", "replace")
        if isinstance(v, str):
            return norm.text(v)
        arr = np.asarray(v)
        if arr.dtype.kind in "fc":
            return [_sig12(x) for x in arr.ravel().tolist()] if arr.ndim else _sig12(arr)
        return arr.tolist()

    def values(arr):
        arr = np.asarray(arr)
        if arr.dtype.kind == "f":
            return [_sig12(x) for x in arr.ravel().tolist()]
        if arr.dtype.kind in "SUO":
            return [norm.text(x.decode() if isinstance(x, bytes) else str(x))
                    for x in arr.ravel().tolist()]
        return arr.ravel().tolist()

    out = {}
    try:
        import xarray as xr

        with xr.open_dataset(path, engine="h5netcdf", decode_times=False) as ds:
            out["attrs"] = {k: attr(v) for k, v in sorted(ds.attrs.items())}
            out["dims"] = {k: int(v) for k, v in sorted(ds.sizes.items())}
            out["variables"] = {}
            for name in sorted(list(ds.coords) + list(ds.data_vars)):
                var = ds[name]
                out["variables"][name] = {
                    "coord": name in ds.coords, "dims": list(var.dims),
                    "dtype": str(var.dtype), "shape": list(var.shape),
                    "attrs": {k: attr(v) for k, v in sorted(var.attrs.items())},
                    "values": values(var.values)}
    except Exception as exc:  # noqa: BLE001  not netCDF: h5py's view, or say why not
        try:
            import h5py

            with h5py.File(path, "r") as f:
                items = {}

                def visit(name, obj):
                    entry = {"attrs": {k: attr(v) for k, v in sorted(obj.attrs.items())}}
                    if isinstance(obj, h5py.Dataset):
                        entry.update(shape=list(obj.shape), dtype=str(obj.dtype),
                                     values=values(obj[()]))
                    items[name] = entry

                f.visititems(visit)
                out = {"h5py": items,
                       "attrs": {k: attr(v) for k, v in sorted(f.attrs.items())}}
        except Exception as exc2:  # noqa: BLE001
            out = {"unreadable": f"{type(exc).__name__}; {type(exc2).__name__}"}
    return json.dumps(out, indent=1, sort_keys=True, ensure_ascii=False) + "\n"


_DATA_URI = re.compile(r"data:image/png;base64,([A-Za-z0-9+/=]+)")


def _normalise_file(src: Path, rel: str, norm: Normaliser):
    """(relative name, text) of a stored summary of one written file."""
    import base64

    data = src.read_bytes()
    suffix = src.suffix.lower()
    if suffix == ".png" or data[:8] == b"\x89PNG\r\n\x1a\n":  # optuna's artifacts: no suffix
        size = _png_size(data)
        return rel + ".summary", f"PNG {size[0]} x {size[1]} pixels\n" if size else "not a PNG\n"
    if suffix in (".nc", ".h5", ".hdf5", ".netcdf"):
        return rel + ".summary.json", _summarise_dataset(src, norm)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        return rel + ".summary", f"binary, {len(data)} bytes\n"

    def png_uri(m):
        size = _png_size(base64.b64decode(m.group(1)))
        return f"data:image/png;<PNG {size[0]} x {size[1]}>" if size else "data:image/png;<?>"

    text = _DATA_URI.sub(png_uri, text)
    name = src.name
    if suffix == ".json" or (not suffix and text.lstrip().startswith("{")):
        try:
            obj = json.loads(text)
        except ValueError:  # not one JSON document (an artifact of another kind)
            return rel, norm.text(text)
        obj = norm.json_obj(obj)
        if name == ".xphd-files.json":
            obj = _manifest_without_png_hashes(obj)
        return rel, json.dumps(obj, indent=1, ensure_ascii=False) + "\n"
    return rel, norm.text(text)


def _manifest_without_png_hashes(obj):
    """xphd's manifest (.xphd-files.json) with its sha256 values masked: they hash the raw
    files, PNG bytes and timestamps included; the files themselves are in the snapshot,
    normalised, and the manifest's names, sets and pending state are kept."""
    for key in ("files", "pending"):
        entries = obj.get(key) if isinstance(obj, dict) else None
        if isinstance(entries, dict):
            for name, entry in entries.items():
                if isinstance(entry, dict):
                    for k in entry:
                        if "sha" in k and entry[k] is not None:
                            entry[k] = "<sha256>"
    return obj


# ---------------------------------------------------------------------------------------
# Running cases


def _tree_state(roots):
    state = {}
    for root in roots:
        root = Path(root)
        if root.is_file():
            paths = [root]
        elif root.is_dir():
            paths = [p for p in root.rglob("*") if p.is_file()]
        else:
            paths = []
        for p in paths:
            try:
                state[str(p)] = hashlib.sha256(p.read_bytes()).hexdigest()
            except OSError:
                pass
    return state


class Snapshot:
    def __init__(self, out: Path, tmp: Path):
        self.out = out
        self.tmp = tmp
        self.norm = Normaliser(tmp)
        self.index = []
        from xphd import cli

        self.cli = cli

    def case(self, name, argv, watch=()):
        """Run ``xphd argv`` in this process; store what it printed, returned and wrote
        (files created or changed under the ``watch`` folders/files)."""
        watch = [self.tmp / w for w in watch]
        before = _tree_state(watch)
        out, err = io.StringIO(), io.StringIO()
        _seed_global_generators()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():  # fresh "once" registries for every case
            try:
                rc = self.cli.main(list(argv))
            except SystemExit as exc:  # main returns its status; a stray exit says so
                rc = f"SystemExit {exc.code}"
            except BaseException as exc:  # noqa: BLE001  recorded, not raised
                rc = f"raised {type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}"
        after = _tree_state(watch)
        folder = self.out / name
        folder.mkdir(parents=True)
        (folder / "argv.txt").write_text(self.norm.text(" ".join(argv)) + "\n")
        stdout, stderr = self.norm.text(out.getvalue()), self.norm.text(err.getvalue())
        (folder / "stdout.txt").write_text(stdout)
        (folder / "stderr.txt").write_text(stderr)
        (folder / "rc.txt").write_text(f"{rc}\n")
        written = sorted(p for p, h in after.items() if before.get(p) != h)
        removed = sorted(p for p in before if p not in after)
        stored = {}
        for p in written:
            rel = os.path.relpath(p, self.tmp)
            stored_name, text = _normalise_file(Path(p), self.norm.text(rel), self.norm)
            stored.setdefault(stored_name, []).append(text)
        for stored_name, texts in stored.items():  # names made equal by normalisation
            for i, text in enumerate(sorted(texts)):
                target = folder / "files" / (stored_name if len(texts) == 1
                                             else f"{stored_name}.{i + 1}")
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_text(text)
        if removed:
            (folder / "removed.txt").write_text(
                "".join(self.norm.text(os.path.relpath(p, self.tmp)) + "\n" for p in removed))
        first = next((line for line in stderr.splitlines() if line.strip()), "")
        self.index.append((name, rc, first))
        return rc, stdout, stderr


def _seed_global_generators():
    """Seed the process-wide generators before every case. xphd seeds what it samples,
    but SALib's sobol.analyze takes ``seed=0`` for "no seed" (``if seed:``) and then
    draws its bootstrap from numpy's global generator: ``recommend`` (which passes
    seed=0) and ``sensitivity --seed 0`` give other confidence intervals at every run.
    Seeding the global generators makes each case reproducible on its own, whatever ran
    before it."""
    import random

    import numpy as np

    random.seed(0)
    np.random.seed(0)


def _davies(data):
    """The study on Davies's law: permeability = "davies", no Kozeny-Carman factor."""
    data = json.loads(json.dumps(data))
    data.setdefault("layer", {})["permeability"] = "davies"
    for section in ("layer", "robustness", "uncertainty"):
        data.get(section, {}).pop("kozeny_k", None)
    for case in data.get("load_case", []):
        case.pop("kozeny_k", None)
    return data


def _tiny_sweep(data):
    """The study with a [sweep] of SWEEP_POINTS per searched design variable (other
    [sweep] keys kept, grid sizes of the shipped file replaced)."""
    data = json.loads(json.dumps(data))
    sweep = dict(data.get("sweep", {}))
    for var in ("sigma0", "thickness", "fibre_diameter"):
        box = data.get("design", {}).get(var)
        if isinstance(box, list):
            sweep[var] = SWEEP_POINTS
        else:
            sweep.pop(var, None)
    data["sweep"] = sweep
    return data


def _best_design(path: Path):
    """(design NAME=VALUE list, final thickness, peak force) of a run's best.json."""
    try:
        best = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    design = best.get("design") or {}
    outputs = best.get("outputs") or {}
    if not design and "load_cases" in best:
        return None
    vals = []
    for name in ("sigma0", "thickness", "fibre_diameter"):
        v = design.get(name)
        if isinstance(v, dict):
            v = v.get("value")
        if v is None:
            return None
        vals.append(f"{name}={float(v)!r}")

    def out(name):
        v = outputs.get(name)
        if isinstance(v, dict):
            v = v.get("value")
        return None if v is None else float(v)

    return vals, out("final_thickness"), out("peak_force")


def snapshot(out: Path, studies: Path = REPO / "studies"):
    if out.exists() and any(out.iterdir()):
        print(f"golden: error: {out}: exists and is not empty", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="xphd-golden-"))
    cwd = os.getcwd()
    try:
        shutil.copytree(studies, tmp / "studies")
        (tmp / "init").mkdir()
        os.chdir(tmp)
        snap = Snapshot(out, tmp)
        _warm_up(snap, tmp)
        _shipped(snap, tmp)
        _matrix(snap, tmp)
        _index(snap, out)
    finally:
        os.chdir(cwd)
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"golden: {len(snap.index)} cases in {time.monotonic() - start:.0f} s -> {out}")
    return 0


def _warm_up(snap, tmp):
    """Load (or compile) the kernels before the first recorded case, unrecorded."""
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        snap.cli.main(["run", "studies/drop-test.toml", "--trials", "4", "--quiet",
                       "--out", str(tmp / "warm-up")])
    shutil.rmtree(tmp / "warm-up", ignore_errors=True)


def _shipped(snap, tmp):
    snap.case("standards-table", ["standards"])
    snap.case("standards-json", ["standards", "--format", "json"])
    snap.case("init-plain", ["init", "liner", "--out", "init/liner.toml"], watch=["init"])
    snap.case("init-en1078", ["init", "helmet", "--standard", "EN 1078",
                              "--out", "init/helmet.toml"], watch=["init"])
    snap.case("init-bad-standard", ["init", "x", "--standard", "EN 9999",
                                    "--out", "init/x.toml"], watch=["init"])
    for study in sorted((tmp / "studies").glob("*.toml")):
        _one_study(snap, tmp, study)
    _extras(snap, tmp)
    for study in sorted((tmp / "studies" / "fronts").glob("*.toml")):
        stem = study.stem
        rel = f"studies/fronts/{study.name}"
        o = f"out/fronts/{stem}"
        snap.case(f"front-{stem}-pareto", ["pareto", rel, "--points", PARETO_POINTS,
                                           "--trials", PARETO_TRIALS, "--out", o], watch=[o])
        snap.case(f"front-{stem}-pareto-json", ["pareto", rel, "--points", PARETO_POINTS,
                                                "--trials", PARETO_TRIALS, "--out", o,
                                                "--format", "json"], watch=[o])
        snap.case(f"front-{stem}-run", ["run", rel, "--trials", "8", "--quiet",
                                        "--out", f"out/fronts/{stem}-run"],
                  watch=[f"out/fronts/{stem}-run"])


def _extras(snap, tmp):
    """Options beyond the per-study defaults, on the drop test."""
    rel, o = "studies/drop-test.toml", "out/drop-test"
    snap.case("extra-drop-test-sensitivity-seed0", [  # the default seed (see above)
        "sensitivity", rel, "--samples", SENS_SAMPLES, "--out", f"{o}-seed0",
        *MATRIX_DESIGN], watch=[f"{o}-seed0"])
    snap.case("extra-drop-test-sensitivity-morris", [
        "sensitivity", rel, "--method", "morris", "--samples", "16", "--seed", SENS_SEED,
        "--out", f"{o}-morris", "--format", "json", *MATRIX_DESIGN], watch=[f"{o}-morris"])
    best = _best_design(tmp / o / "best.json")
    if best is not None and best[1] is not None and best[2] is not None:
        args = [a for d in best[0] for a in ("--design", d)]
        snap.case("extra-drop-test-fit-two", [
            "fit", rel, *args, "--final-thickness", f"{best[1]!r} +- 2 %", "--peak-force",
            f"{best[2] * 1.05!r} +- 5 %", "--fit", "alpha_bar,kozeny_k", "--out",
            f"{o}-fit-two"], watch=[f"{o}-fit-two"])
    h5 = f"{o}-sweep/sweep.h5"
    if (tmp / h5).exists():
        snap.case("extra-drop-test-query-sel", [
            "query", h5, "--sel", "thickness=3.5 mm", "--where", "peak_force < 5 kN",
            "--columns", "sigma0,fibre_diameter,peak_force,final_porosity", "--sort",
            "peak_force", "--desc"])


def _one_study(snap, tmp, study):
    stem = study.stem
    rel = f"studies/{study.name}"
    o = f"out/{stem}"
    snap.case(f"study-{stem}-run", ["run", rel, "--trials", str(RUN_TRIALS), "--jobs", "1",
                                    "--quiet", "--out", o], watch=[o])
    snap.case(f"study-{stem}-recommend", ["recommend", rel, "--quiet", "--out", o], watch=[o])
    snap.case(f"study-{stem}-sensitivity", ["sensitivity", rel, "--samples", SENS_SAMPLES,
                                            "--seed", SENS_SEED, "--out", o], watch=[o])
    best = _best_design(tmp / o / "best.json")
    if best is not None:
        design, final, peak = best
        args = [a for d in design for a in ("--design", d)]
        if final is not None:
            snap.case(f"study-{stem}-fit-final", ["fit", rel, *args, "--final-thickness",
                                                  repr(final), "--out", f"{o}-fit-final"],
                      watch=[f"{o}-fit-final"])
        if final is not None and peak is not None:
            snap.case(f"study-{stem}-fit-both", ["fit", rel, *args, "--final-thickness",
                                                 repr(final), "--peak-force", repr(peak),
                                                 "--out", f"{o}-fit-both"],
                      watch=[f"{o}-fit-both"])
    else:
        snap.case(f"study-{stem}-fit-final", ["fit", rel, "--final-thickness", "2 mm",
                                              "--out", f"{o}-fit-final"],
                  watch=[f"{o}-fit-final"])
    data = tomllib.loads(study.read_text())
    swept = tmp / "variants" / "sweep" / study.name
    swept.parent.mkdir(parents=True, exist_ok=True)
    swept.write_text(dump_toml(_tiny_sweep(data)))
    h5 = f"{o}-sweep/sweep.h5"
    rel_swept = os.path.relpath(swept, tmp)
    snap.case(f"study-{stem}-sweep", ["sweep", rel_swept, "--quiet", "--out", h5],
              watch=[f"{o}-sweep"])
    if (tmp / h5).exists():
        snap.case(f"study-{stem}-query-info", ["query", h5, "--info"])
        snap.case(f"study-{stem}-query-csv", ["query", h5, "--format", "csv",
                                              "--limit", "100000"])
        snap.case(f"study-{stem}-query-json", ["query", h5, "--format", "json",
                                               "--limit", "100000"])
        snap.case(f"study-{stem}-query-sorted", ["query", h5, "--where",
                                                 "bottomed_out == 0", "--sort", "peak_force",
                                                 "--limit", "5", "--format", "csv"])


SHAPES = {"sphere": "drop-test.toml", "disc": "heel-drop-disc.toml",
          "strip": "plate-drop-strip.toml", "cylinder": "kerb-strike-cylinder.toml"}
LAWS = ("kozeny-carman", "davies")
FORCHHEIMER = (0, 0.3)
COMMANDS = ("run", "pareto", "sweep", "sensitivity", "fit", "recommend")
MATRIX_DESIGN = ["--design", "sigma0=0.1", "--design", "thickness=5 mm",
                 "--design", "fibre_diameter=20 um"]


def _matrix_variant(shape, law, forchheimer, two_objectives=False):
    data = tomllib.loads((REPO / "studies" / SHAPES[shape]).read_text())
    tag = f"m-{'kc' if law == 'kozeny-carman' else 'davies'}-f{forchheimer}-{shape}"
    data["name"] = tag + ("-front" if two_objectives else "")
    if law == "davies":
        data = _davies(data)
    if forchheimer:
        data.setdefault("layer", {})["forchheimer"] = forchheimer
    data = _tiny_sweep(data)
    search = dict(data.get("search", {}))
    search["trials"] = MATRIX_TRIALS
    data["search"] = search
    if two_objectives:
        data["objective"] = {"minimise": ["peak_force", "thickness"]}
    return tag, data


def _matrix(snap, tmp):
    vdir = tmp / "variants" / "matrix"
    vdir.mkdir(parents=True, exist_ok=True)
    snap.matrix = {}
    for law in LAWS:
        for forch in FORCHHEIMER:
            for shape in SHAPES:
                tag, data = _matrix_variant(shape, law, forch)
                _, front = _matrix_variant(shape, law, forch, two_objectives=True)
                path = vdir / f"{tag}.toml"
                path.write_text(dump_toml(data))
                fpath = vdir / f"{tag}-front.toml"
                fpath.write_text(dump_toml(front))
                rel, frel = os.path.relpath(path, tmp), os.path.relpath(fpath, tmp)
                o = f"out/matrix/{tag}"
                argvs = {
                    "run": (["run", rel, "--trials", str(MATRIX_TRIALS), "--jobs", "1",
                             "--quiet", "--out", o], [o]),
                    "pareto": (["pareto", frel, "--points", "3", "--trials",
                                str(MATRIX_TRIALS), "--out", f"{o}-pareto"], [f"{o}-pareto"]),
                    "sweep": (["sweep", rel, "--quiet", "--out", f"{o}-sweep/sweep.h5"],
                              [f"{o}-sweep"]),
                    "sensitivity": (["sensitivity", rel, *MATRIX_DESIGN, "--samples",
                                     SENS_SAMPLES, "--seed", SENS_SEED, "--out",
                                     f"{o}-sens"], [f"{o}-sens"]),
                    "fit": (["fit", rel, *MATRIX_DESIGN, "--final-thickness", "2 mm",
                             "--out", f"{o}-fit"], [f"{o}-fit"]),
                    "recommend": (["recommend", rel, "--quiet", "--out", f"{o}-rec"],
                                  [f"{o}-rec"]),
                }
                for command in COMMANDS:
                    argv, watch = argvs[command]
                    rc, _, stderr = snap.case(f"{tag}-{command}", argv, watch=watch)
                    errors = [line for line in stderr.splitlines()
                              if line.startswith("xphd") and "error" in line]
                    snap.matrix[(law, forch, shape, command)] = (rc, errors[0] if errors
                                                                 else "")


def _index(snap, out):
    lines = [f"{name}\trc={rc}\t{first}" for name, rc, first in snap.index]
    (out / "index.txt").write_text("\n".join(lines) + "\n")
    rows = ["| law | C_F | shape | " + " | ".join(COMMANDS) + " |",
            "|---|---|---|" + "---|" * len(COMMANDS)]
    messages = {}
    for law in LAWS:
        for forch in FORCHHEIMER:
            for shape in SHAPES:
                cells = []
                for command in COMMANDS:
                    rc, err = snap.matrix[(law, forch, shape, command)]
                    if rc == 0:
                        cells.append("ran")
                    elif err:
                        key = re.sub(r"^xphd: error: [^:]*: ", "", err)
                        n = messages.setdefault(key, len(messages) + 1)
                        cells.append(f"rc {rc} (E{n})")
                    else:
                        cells.append(f"rc {rc}")
                rows.append(f"| {law} | {forch} | {shape} | " + " | ".join(cells) + " |")
    rows.append("")
    rows += [f"E{n}: {m}" for m, n in messages.items()]
    (out / "matrix.md").write_text("\n".join(rows) + "\n")


# ---------------------------------------------------------------------------------------
# Compare


def _files(root: Path):
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def compare(a: Path, b: Path):
    for d in (a, b):
        if not d.is_dir():
            print(f"golden: error: {d}: not a snapshot folder", file=sys.stderr)
            return 2
    cases_a = {p.name for p in a.iterdir() if p.is_dir()}
    cases_b = {p.name for p in b.iterdir() if p.is_dir()}
    differ = False
    for name in sorted(cases_a - cases_b):
        print(f"missing case (only in {a}): {name}")
        differ = True
    for name in sorted(cases_b - cases_a):
        print(f"extra case (only in {b}): {name}")
        differ = True
    files_a, files_b = _files(a), _files(b)
    for rel in sorted(files_a | files_b):
        fa, fb = a / rel, b / rel
        if rel not in files_b:
            if rel.split(os.sep)[0] in cases_b:
                print(f"only in {a}: {rel}")
                differ = True
            continue
        if rel not in files_a:
            if rel.split(os.sep)[0] in cases_a:
                print(f"only in {b}: {rel}")
                differ = True
            continue
        ta, tb = fa.read_text(errors="replace"), fb.read_text(errors="replace")
        if ta != tb:
            differ = True
            sys.stdout.writelines(difflib.unified_diff(
                ta.splitlines(keepends=True), tb.splitlines(keepends=True),
                fromfile=str(fa), tofile=str(fb)))
            if not ta.endswith("\n") or not tb.endswith("\n"):
                print()
    print("golden: identical" if not differ else "golden: snapshots differ")
    return 1 if differ else 0


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("snapshot", help="take a snapshot into DIR")
    p.add_argument("--out", required=True, type=Path)
    p.add_argument("--studies", type=Path, default=REPO / "studies",
                   help="the shipped studies to copy (default: this checkout's studies/)")
    p = sub.add_parser("compare", help="diff two snapshots; exit 0 identical, 1 not")
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    args = parser.parse_args(argv)
    if args.command == "snapshot":
        return snapshot(args.out, args.studies)
    return compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
