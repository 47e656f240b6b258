#!/usr/bin/env python3
"""Runs clang-tidy (config: .clang-tidy) over the project's own sources; also the ctest test
lint.clang_tidy.

  scripts/tidy.py          the sources changed since the commit in .ci/tidy-clean-at (the last
                           one the whole tree passed at) and every source that includes a changed
                           header, less those whose exact input already passed (the cache below)
  scripts/tidy.py --all    the whole tree, uncached (about 5 min on 2 cores); on success it
                           writes HEAD to .ci/tidy-clean-at (commit that to move the baseline)

The cache is keyed by content, as ccache is: clang-tidy's version, .clang-tidy, the source's path
in the tree, its compile flags and the source as clang preprocesses it (every header it includes,
the project's and the system's). A source whose key passed before is not checked again, whatever
the clone or the commit; any change to what clang-tidy would read gives a new key. The keys live
in $ANKLE_TIDY_CACHE (default ~/.cache/ankle-tidy), one empty file each.
"""
import concurrent.futures
import hashlib
import json
import os
import pathlib
import re
import shlex
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
SCOPE = ("core/", "drivers/", "safety/", "server/", "tools/")
BASELINE = ROOT / ".ci" / "tidy-clean-at"
CACHE = pathlib.Path(os.environ.get("ANKLE_TIDY_CACHE",
                                    pathlib.Path.home() / ".cache" / "ankle-tidy"))
JOBS = os.cpu_count() or 2
TIDY_DB = ROOT / "build" / "tidy"


def git(*args):
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)


def tree_sources():
    r = git("ls-files", "*.cpp")
    files = r.stdout.split() if r.returncode == 0 else []
    if not files:  # not a git checkout: every source on disk
        files = [str(p.relative_to(ROOT)) for d in SCOPE for p in (ROOT / d).rglob("*.cpp")]
    return sorted(f for f in files if f.startswith(SCOPE))


def changed_sources(base, everything):
    diff = git("diff", "--name-only", base, "--").stdout.split()
    untracked = git("ls-files", "--others", "--exclude-standard").stdout.split()
    changed = set(diff) | set(untracked)
    picked = {f for f in changed if f.endswith(".cpp") and f.startswith(SCOPE)}
    # A changed header re-checks every source that includes it.
    for header in (h for h in changed if h.endswith(".hpp")):
        name = header.split("/include/", 1)[1] if "/include/" in header else os.path.basename(header)
        for source in everything:
            try:
                if name in (ROOT / source).read_text(errors="replace"):
                    picked.add(source)
            except OSError:
                pass
    return sorted(f for f in picked if (ROOT / f).is_file())


def compile_commands():
    """The plain build's compile command of each source, also written as a database of its own:
    the sanitizer twins compile the same sources again, and clang-tidy would check a source once
    per command it finds for it."""
    path = ROOT / "build" / "compile_commands.json"
    if not path.is_file():
        subprocess.run([str(ROOT / "scripts" / "build.sh")], check=True)
    entries = {}
    for entry in json.loads(path.read_text()):
        if re.search(r"_[at]san\.dir/", entry.get("output", "") + entry.get("command", "")):
            continue
        source = pathlib.Path(entry["directory"], entry["file"]).resolve()
        try:
            entries.setdefault(str(source.relative_to(ROOT)), entry)
        except ValueError:
            continue
    TIDY_DB.mkdir(parents=True, exist_ok=True)
    (TIDY_DB / "compile_commands.json").write_text(json.dumps(list(entries.values()), indent=1))
    return entries


def preprocess_args(entry):
    """The compile command turned into `clang++ -E` of the same source with the same flags."""
    args = entry["arguments"] if "arguments" in entry else shlex.split(entry["command"])
    out, skip = [], False
    for a in args[1:]:
        if skip:
            skip = False
            continue
        if a in ("-o", "-MF", "-MT", "-MQ"):
            skip = True
            continue
        if a in ("-c", "-MD", "-MMD") or a.startswith(("-o", "-MF")):
            continue
        if a.endswith(("ccache", "/c++", "/g++", "/clang++")) or a in ("c++", "g++", "clang++"):
            continue  # a compiler launcher before the compiler
        out.append(a)
    # -C keeps the comments (NOLINT is one), -dD the macro definitions.
    return ["clang++", "-E", "-P", "-C", "-dD", *out, "-o", "-"]


def cache_key(rel, entry, salt):
    flags = preprocess_args(entry)
    r = subprocess.run(flags, cwd=entry["directory"], capture_output=True)
    if r.returncode != 0:
        return None  # not preprocessable by clang here: check it every time
    h = hashlib.sha256(salt)
    h.update(rel.encode())
    h.update(b"\0")
    h.update(" ".join(a for a in flags if str(ROOT) not in a).encode())
    h.update(b"\0")
    # The tree's own path (in __FILE__, or a -D of a path) differs from clone to clone.
    h.update(r.stdout.replace(str(ROOT).encode(), b"."))
    return h.hexdigest()


def tidy(rel):
    r = subprocess.run(["clang-tidy", "-p", str(TIDY_DB), "--quiet", str(ROOT / rel)],
                       cwd=ROOT, capture_output=True, text=True)
    text = "\n".join(line for line in (r.stdout + r.stderr).splitlines()
                     if "warnings generated" not in line)
    return r.returncode, text


def main():
    mode_all = "--all" in sys.argv[1:]
    os.chdir(ROOT)
    everything = tree_sources()
    base = BASELINE.read_text().strip() if BASELINE.is_file() else ""
    usable = bool(base) and git("cat-file", "-e", base + "^{commit}").returncode == 0
    if mode_all or not usable:
        if not mode_all:
            print("tidy: no usable baseline in .ci/tidy-clean-at: checking the whole tree")
        files = everything
    else:
        files = changed_sources(base, everything)
        print(f"tidy: {len(files)} of {len(everything)} sources changed since {base[:12]}")

    commands = compile_commands()
    version = subprocess.run(["clang-tidy", "--version"], capture_output=True).stdout
    salt = version + (ROOT / ".clang-tidy").read_bytes()
    keys = {}
    if files:  # --all checks every source, and records what passed
        CACHE.mkdir(parents=True, exist_ok=True)
        with concurrent.futures.ThreadPoolExecutor(JOBS) as pool:
            for rel, key in zip(files, pool.map(
                    lambda f: cache_key(f, commands[f], salt) if f in commands else None, files)):
                keys[rel] = key
    if not mode_all and files:
        cached = [f for f in files if keys[f] and (CACHE / keys[f]).exists()]
        files = [f for f in files if f not in cached]
        if cached:
            print(f"tidy: {len(cached)} of them passed before with the same input (cache {CACHE})")

    failed = []
    with concurrent.futures.ThreadPoolExecutor(JOBS) as pool:
        for rel, (status, text) in zip(files, pool.map(tidy, files)):
            if text.strip():
                print(text)
            if status != 0:
                failed.append(rel)
            elif keys.get(rel):
                (CACHE / keys[rel]).touch()
    if failed:
        print("tidy: clang-tidy found problems in " + ", ".join(failed))
        return 1
    print(f"tidy: {len(files)} files checked, clean")
    if mode_all:
        BASELINE.write_text(git("rev-parse", "HEAD").stdout)
        print(f"tidy: baseline moved to {BASELINE.read_text().strip()} (.ci/tidy-clean-at)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
