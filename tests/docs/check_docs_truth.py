#!/usr/bin/env python3
"""The layout the README and docs/architecture.md describe is the tree's (ctest lint.docs_truth):
every file, folder and library they name in backticks exists, and every API route they name is
one of docs/openapi.json (whose every operation api.contract checks against the running server).

  tests/docs/check_docs_truth.py [FILE.md ...]     (default: README.md docs/architecture.md)

A name counts as a path when it has a source extension or a slash and no spaces; a bare file
name must exist somewhere in the tree, a path with a folder exactly there. A route is a name
that starts with "/": "{a,b}" lists alternatives, "{id}" is a parameter. A library is an
`ankle_*` name: some CMakeLists.txt must define it. Prints one line per name that is not there
and ends with "N passed, N failed"."""
import itertools
import json
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
EXTENSIONS = (".cpp", ".hpp", ".h", ".c", ".py", ".js", ".md", ".sh", ".xml", ".idl", ".toml",
              ".json", ".cmake", ".txt", ".service", ".html", ".css", ".eds")
TOP_FOLDERS = ("core", "drivers", "safety", "server", "web", "idl", "tests", "docs", "bench",
               "tools", "scripts", "packaging", "cmake", ".ci")
# Routes outside the REST API: the tablet UI's root and the API's own prefix.
NON_API_ROUTES = {"/", "/api/v1"}


def tree_files():
    r = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    files = r.stdout.split() if r.returncode == 0 and r.stdout.strip() else [
        str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file() and "build" not in p.parts]
    return files


def expand(route):
    """"/device/{reset,home}" -> ["/device/reset", "/device/home"]; "{id}" stays."""
    parts = re.split(r"(\{[^}]*,[^}]*\})", route)
    choices = [p[1:-1].split(",") if p.startswith("{") and "," in p else [p] for p in parts]
    return ["".join(c) for c in itertools.product(*choices)]


def normalise(route):
    route = route.split("?", 1)[0].rstrip("/") or "/"
    if route.startswith("/api/v1/"):
        route = route[len("/api/v1"):]
    return re.sub(r"\{[^}]*\}", "{}", route)


def main(argv):
    docs = [ROOT / p for p in (argv or ["README.md", "docs/architecture.md"])]
    files = tree_files()
    file_set = set(files)
    folders = {str(pathlib.PurePosixPath(f).parent) for f in files}
    folders |= {str(p) for f in files for p in pathlib.PurePosixPath(f).parents}
    basenames = {pathlib.PurePosixPath(f).name for f in files}
    with open(ROOT / "docs" / "openapi.json") as f:
        api_routes = {normalise(p) for p in json.load(f)["paths"]}
    libraries = set()
    for cm in (f for f in files if f.endswith("CMakeLists.txt") or f.endswith(".cmake")):
        text = (ROOT / cm).read_text(errors="replace")
        libraries |= set(re.findall(r"ankle_library\(\s*(ankle_\w+)", text))
        libraries |= set(re.findall(r"add_library\(\s*(ankle_\w+)", text))

    passed, failed = 0, []
    for doc in docs:
        text = doc.read_text()
        # Code blocks hold commands and examples, not the layout.
        text = re.sub(r"```.*?```", "", text, flags=re.S)
        for name in sorted(set(re.findall(r"`([^`\n]+)`", text))):
            name = name.strip()
            where = f"{doc.relative_to(ROOT)}: `{name}`"
            if " " in name or "*" in name or "<" in name or "$" in name:
                continue
            if name.startswith(("/etc/", "/usr/", "/var/", "/lib/", "/run/", "/tmp", "/dev", "/proc")) or \
                    name in ("/usr/bin", "/etc", "/usr", "/var"):
                continue  # where the package installs, not a route
            if name.startswith("/"):
                for route in expand(name):
                    ok = route in NON_API_ROUTES or normalise(route) in api_routes
                    passed, failed = (passed + 1, failed) if ok else (
                        passed, failed + [f"{where}: no route {route} in docs/openapi.json"])
                continue
            if re.fullmatch(r"ankle_\w+", name) and not name.endswith(("_s", "_hz")):
                ok = name in libraries or name.removesuffix("_asan") in libraries
                passed, failed = (passed + 1, failed) if ok else (
                    passed, failed + [f"{where}: no library of that name in any CMakeLists.txt"])
                continue
            path = name.rstrip("/")
            if "::" in path or "(" in path or "=" in path:
                continue
            is_path = path.endswith(EXTENSIONS) or ("/" in path and path.split("/")[0] in TOP_FOLDERS)
            if not is_path:
                continue
            if "/" in path:
                # On disk too: what the build makes in the tree (web/vendor/) is not in git.
                ok = path in file_set or path in folders or (ROOT / path).exists()
            else:
                ok = path in basenames
            passed, failed = (passed + 1, failed) if ok else (
                passed, failed + [f"{where}: no such file or folder in the tree"])
    for line in failed:
        print(line)
    print(f"{passed} passed, {len(failed)} failed")
    return 1 if failed or passed == 0 else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
