"""Mutation check: does the quick test suite kill every planted bug of ``tools/mutations.py``?

For each mutation (one exact textual replacement in one package file) the repository is
copied to a temporary directory (without ``.git``, ``results``, ``runs``, caches), the
replacement is applied there, and the quick suite runs in the copy::

    python -m pytest -m "not slow" -x -q -p no:cacheprovider

(without ``tests/test_mutation_list.py``, which fails for any planted mutation by design)
with the copy as working directory and ``PYTHONPATH``, so that the copy's packages shadow the
editable install of the original checkout. Before the mutations, two self-checks run in a
copy: ``import affenv, baselines, agents`` must resolve inside the copy, and a deliberately
broken canary (``affenv/__init__.py`` raising at import) must fail the suite; then the
unmutated suite must pass (else every "kill" would mean nothing).

Usage (from the repository root; ``docs/testing.md`` has timings and the latest table)::

    python tools/mutation_check.py --list                # the mutations, nothing run
    python tools/mutation_check.py --only levant_phi2_sign compensation_h1_sign
    nohup python tools/mutation_check.py --markdown /tmp/mutation.md > /tmp/mutation.log 2>&1 &

Options: ``--jobs N`` mutations in parallel (default 1: the quick suite is single-threaded
and others share the machine), ``--timeout S`` per mutation (a timeout counts as killed, and is
marked), ``--rev REV`` test a committed revision (``git archive``) instead of the working
tree, ``--pytest-args "..."`` extra pytest arguments (e.g. ``--ignore=...`` while a test file
is broken by work in progress; they are printed with the results), ``--log-dir`` keeps every
run's full pytest output. Exit status: 0 if every mutation was killed, 1 if any survived, did
not apply (its text is not found exactly once) or a self-check failed.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tarfile
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repository root
from tools.mutations import MUTATIONS, Mutation  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
EXCLUDE = {".git", "results", "runs", "build", "dist", "__pycache__", ".pytest_cache",
           ".ruff_cache", ".mypy_cache"}
QUICK = [sys.executable, "-m", "pytest", "-m", "not slow", "-x", "-q", "-p", "no:cacheprovider"]
#: tests/test_mutation_list.py checks that each mutation's text occurs in the code, so it
#: fails for every planted mutation: it is left out of the runs (it is not a kill)
LIST_TEST = "--ignore=tests/test_mutation_list.py"
CANARY = Mutation("canary_broken_import", "affenv/__init__.py", "", "",
                  "self-check: the copy's affenv raises at import")
_FAILED = re.compile(r"^(FAILED|ERROR) (\S+)", re.MULTILINE)


@dataclass
class Result:
    mutation: Mutation
    status: str  # "killed", "survived", "timeout", "not applied"
    test: str
    seconds: float
    output: str


def _ignored(directory: str, names: list[str]) -> set[str]:
    return {n for n in names if n in EXCLUDE or n.endswith(".egg-info")}


def make_template(rev: str | None, into: Path) -> Path:
    """The unmutated source tree: the working tree of ``ROOT``, or ``rev`` via git archive."""
    template = into / "template"
    if rev is None:
        shutil.copytree(ROOT, template, ignore=_ignored, symlinks=True)
        return template
    template.mkdir()
    archive = into / "source.tar"
    with archive.open("wb") as out:
        subprocess.run(["git", "archive", "--format=tar", rev], cwd=ROOT, stdout=out,
                       check=True)
    with tarfile.open(archive) as tar:
        try:
            tar.extractall(template, filter="data")
        except TypeError:  # Python < 3.11.4: no extraction filters (the archive is our own)
            tar.extractall(template)
    archive.unlink()
    return template


def apply(mutation: Mutation, tree: Path) -> str | None:
    """Apply ``mutation`` in ``tree``; the reason if it cannot be applied, else None."""
    path = tree / mutation.path
    if mutation is CANARY:
        path.write_text(path.read_text()
                        + '\nraise RuntimeError("mutation-check canary: the copy is imported")\n')
        return None
    if not path.is_file():
        return f"{mutation.path} does not exist"
    text = path.read_text()
    count = text.count(mutation.old)
    if count != 1:
        return f"the text to replace occurs {count} times in {mutation.path} (must be once)"
    path.write_text(text.replace(mutation.old, mutation.new))
    return None


def environment(tree: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tree)  # the copy first (the editable install maps to ROOT)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env.setdefault("SDL_VIDEODRIVER", "dummy")
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    for name in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(name, "1")
    return env


def run_suite(tree: Path, extra: list[str], timeout: float) -> tuple[int | None, str, float]:
    """``(return code or None on timeout, output, seconds)`` of the quick suite in ``tree``."""
    start = time.perf_counter()
    proc = subprocess.Popen(QUICK + [LIST_TEST] + extra, cwd=tree, env=environment(tree),
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
        code: int | None = proc.returncode
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the suite and any worker it started
        out, _ = proc.communicate()
        code = None
    return code, out, time.perf_counter() - start


def first_failure(output: str) -> str:
    match = _FAILED.search(output)
    if match is None:
        return ""
    kind, test = match.groups()
    return test if kind == "FAILED" else f"{test} (error)"


def check_mutation(mutation: Mutation, template: Path, workdir: Path, extra: list[str],
                   timeout: float) -> Result:
    tree = Path(tempfile.mkdtemp(prefix=f"{mutation.name}-", dir=workdir))
    try:
        shutil.rmtree(tree)
        shutil.copytree(template, tree, symlinks=True)
        reason = apply(mutation, tree)
        if reason is not None:
            return Result(mutation, "not applied", reason, 0.0, "")
        code, out, seconds = run_suite(tree, extra, timeout)
    finally:
        shutil.rmtree(tree, ignore_errors=True)
    if code is None:
        return Result(mutation, "timeout", f"(no result in {timeout:.0f} s)", seconds, out)
    if code == 0:
        return Result(mutation, "survived", "", seconds, out)
    test = first_failure(out) or f"(pytest exit status {code}, no test id)"
    if code == 5:  # nothing collected: not a kill
        return Result(mutation, "survived", "(no tests collected)", seconds, out)
    return Result(mutation, "killed", test, seconds, out)


def self_checks(template: Path, workdir: Path, extra: list[str], timeout: float,
                baseline: bool) -> list[str]:
    """Problems that make the results meaningless (empty list: all good)."""
    problems = []
    probe = subprocess.run(
        [sys.executable, "-c", "import affenv, baselines, agents; "
         "print('\\n'.join(m.__file__ for m in (affenv, baselines, agents)))"],
        cwd=template, env=environment(template), capture_output=True, text=True)
    files = probe.stdout.split()
    if probe.returncode != 0 or len(files) != 3 or not all(
            Path(f).resolve().is_relative_to(template.resolve()) for f in files):
        problems.append(f"the copy's packages are not the ones imported: {files} "
                        f"{probe.stderr.strip()[-500:]}")
    canary = check_mutation(CANARY, template, workdir, extra, timeout)
    print(f"self-check: canary {canary.status} ({canary.test}, {canary.seconds:.1f} s)",
          flush=True)
    if canary.status != "killed" or "mutation-check canary" not in canary.output:
        problems.append(f"the deliberately broken copy was not caught: {canary.status}")
    if baseline:
        code, out, seconds = run_suite(template, extra, timeout)
        print(f"self-check: unmutated suite exit {code} in {seconds:.1f} s "
              f"({out.strip().splitlines()[-1] if out.strip() else 'no output'})", flush=True)
        if code != 0:
            problems.append(f"the unmutated quick suite fails: {first_failure(out) or code}; "
                            f"last lines:\n{out[-2000:]}")
    return problems


def markdown_table(results: list[Result]) -> str:
    lines = ["| # | mutation | file | result | killed by | s |", "|---|---|---|---|---|---|"]
    for i, r in enumerate(results, 1):
        lines.append(f"| {i} | `{r.mutation.name}` | `{r.mutation.path}` | {r.status} | "
                     f"{('`' + r.test + '`') if r.test and r.status == 'killed' else r.test} | "
                     f"{r.seconds:.0f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--list", action="store_true", help="list the mutations and exit")
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run only these mutations")
    parser.add_argument("--jobs", type=int, default=1, help="mutations in parallel (1)")
    parser.add_argument("--timeout", type=float, default=900.0,
                        help="seconds per mutation's suite (900)")
    parser.add_argument("--rev", help="test this git revision instead of the working tree")
    parser.add_argument("--pytest-args", default="", help="extra pytest arguments (quoted)")
    parser.add_argument("--no-baseline", action="store_true",
                        help="skip running the unmutated suite first")
    parser.add_argument("--log-dir", type=Path, help="write each run's pytest output here")
    parser.add_argument("--markdown", type=Path, help="also write the table to this file")
    args = parser.parse_args(argv)

    selected = list(MUTATIONS)
    if args.only:
        names = {m.name for m in MUTATIONS}
        unknown = sorted(set(args.only) - names)
        if unknown:
            parser.error(f"unknown mutations {unknown}; see --list")
        selected = [m for m in MUTATIONS if m.name in args.only]
    if args.list:
        for i, m in enumerate(selected, 1):
            print(f"{i:3d} {m.name:45s} {m.path:30s} {m.why}")
        return 0
    if args.jobs < 1:
        parser.error("--jobs must be >= 1")
    # the suite runs on every core by default (pytest-xdist); N mutations side by side run
    # their suites in one process each
    extra = (["-n", "0"] if args.jobs > 1 else []) + shlex.split(args.pytest_args)

    started = time.perf_counter()
    print(f"mutation check: {len(selected)} mutations, source "
          f"{args.rev or 'working tree'} of {ROOT}, jobs {args.jobs}, timeout {args.timeout:.0f} "
          f"s, command: {' '.join(QUICK[1:] + [LIST_TEST] + extra)}", flush=True)
    with tempfile.TemporaryDirectory(prefix="mutation-check-") as tmp:
        workdir = Path(tmp)
        template = make_template(args.rev, workdir)
        problems = self_checks(template, workdir, extra, args.timeout, not args.no_baseline)
        if problems:
            print("SELF-CHECK FAILED, no mutation run:\n" + "\n".join(problems), flush=True)
            return 1
        results: list[Result | None] = [None] * len(selected)
        lock = threading.Lock()
        done = 0

        def one(index: int) -> None:
            nonlocal done
            r = check_mutation(selected[index], template, workdir, extra, args.timeout)
            results[index] = r
            if args.log_dir is not None:
                args.log_dir.mkdir(parents=True, exist_ok=True)
                (args.log_dir / f"{r.mutation.name}.log").write_text(r.output)
            with lock:
                done += 1
                print(f"[{done}/{len(selected)}] {r.status:11s} {r.mutation.name:45s} "
                      f"{r.test} ({r.seconds:.0f} s)", flush=True)
                if r.status == "survived":
                    print("    " + "\n    ".join(r.output.strip().splitlines()[-3:]), flush=True)

        with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
            list(pool.map(one, range(len(selected))))
    final = [r for r in results if r is not None]
    elapsed = time.perf_counter() - started
    counts = {s: sum(r.status == s for r in final)
              for s in ("killed", "timeout", "survived", "not applied")}
    summary = (f"{counts['killed'] + counts['timeout']} of {len(final)} killed "
               f"({counts['timeout']} by timeout), {counts['survived']} survived, "
               f"{counts['not applied']} not applied; {elapsed / 60:.1f} min with "
               f"--jobs {args.jobs}" + (f"; pytest args {extra}" if extra else ""))
    table = markdown_table(final)
    print("\n" + table + "\n\n" + summary, flush=True)
    if args.markdown is not None:
        title = f"# Mutation check, {time.strftime('%Y-%m-%d')}"
        args.markdown.write_text(title + "\n\n" + table + "\n\n" + summary + "\n")
    return 0 if counts["survived"] == counts["not applied"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
