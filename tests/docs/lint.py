#!/usr/bin/env python3
"""docs_lint: checks the project's Markdown (docs/README.md describes the rules).

README.md and docs/**/*.md get every check:
  - every relative link and image ([t](path), ![a](path), [id]: path, <img src>, <a href>)
    resolves to a file or folder of the repository, and a #anchor to a heading of the target
    Markdown file (GitHub's heading ids);
  - every fenced block names its language (```text for output);
  - every command block (```sh, ```bash, ```shell, ```console, ```zsh) has a marker on the line
    before its fence: <!-- example --> or <!-- tested-by: CTEST_NAME[, CTEST_NAME...] -->. Each
    CTEST_NAME must be a test of the build (`ctest --test-dir BUILD -N`). A ```console block runs
    verbatim, so its test must also read the file: the file's path is in the test's command.
Every other *.md of the repository (the folders' READMEs) gets the link checks.

  lint.py --root SRC [--build-dir BUILD] [--ctest CTEST]
  lint.py --selftest FIXTURES     the lint on fixtures/good (must pass) and fixtures/bad (must
                                  report each problem its EXPECT comments name, and exit 1)
Prints one line per problem, FILE:LINE: message, then "docs_lint: N files, M problems".
Exit status 0 when there are no problems. Python 3 standard library only.
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import urllib.parse

COMMAND_LANGS = {"sh", "bash", "shell", "console", "zsh"}
SKIP_DIRS = {".git", "node_modules", "__pycache__"}
FENCE = re.compile(r"^( {0,3})(`{3,}|~{3,})\s*([^`\s]*)[^`]*$")
MARKER = re.compile(r"^\s*<!--\s*(example|tested-by:\s*([A-Za-z0-9_.:/\-]+(?:\s*,\s*[A-Za-z0-9_.:/\-]+)*))\s*-->\s*$")
ATX = re.compile(r"^ {0,3}(#{1,6})(?:\s+(.*?))?(?:\s+#+)?\s*$")
INLINE_LINK = re.compile(r"(!?)\[((?:[^\[\]]|\[[^\[\]]*\])*)\]\(\s*(<[^>]*>|[^()\s]*(?:\([^()\s]*\)[^()\s]*)*)(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*\)")
REF_DEF = re.compile(r"^ {0,3}\[([^\]]+)\]:\s*(<[^>]*>|\S+)")
HTML_ATTR = re.compile(r"<(?:img|a|source)\b[^>]*?\b(src|href)\s*=\s*(\"[^\"]*\"|'[^']*')", re.I)
HTML_ID = re.compile(r"<[a-z][^>]*?\b(?:id|name)\s*=\s*(\"[^\"]*\"|'[^']*')", re.I)
SCHEME = re.compile(r"^[A-Za-z][A-Za-z0-9+.\-]*:")


def slug(text):
    """GitHub's heading id: the rendered text, lower case, punctuation dropped, spaces -> '-'."""
    t = re.sub(r"!\[([^\]]*)\]\([^)]*\)", r"\1", text)
    t = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", t)
    t = re.sub(r"<[^>]+>", "", t)
    t = t.replace("`", "")
    t = re.sub(r"(\*+|~~)", "", t)
    t = t.strip().lower()
    t = re.sub(r"[^\w\- ]", "", t)
    return t.replace(" ", "-")


class Doc:
    """A Markdown file split into lines, with fenced blocks and headings found."""

    def __init__(self, path):
        self.path = path
        with open(path, encoding="utf-8") as f:
            self.lines = f.read().split("\n")
        self.in_fence = [False] * len(self.lines)
        self.fences = []  # (line index, char, language)
        self.unclosed = None
        fence = None
        for i, line in enumerate(self.lines):
            if fence is None:
                m = FENCE.match(line)
                if m and not (m.group(2)[0] == "`" and "`" in line[len(m.group(1)) + len(m.group(2)):]):
                    fence = (m.group(2)[0], len(m.group(2)))
                    self.fences.append((i, m.group(2)[0], m.group(3).lower()))
                    self.in_fence[i] = True
                continue
            self.in_fence[i] = True
            s = line.strip()
            if len(line) - len(line.lstrip(" ")) <= 3 and s and set(s) == {fence[0]} and len(s) >= fence[1]:
                fence = None
        if fence is not None:
            self.unclosed = self.fences[-1][0]
        self._anchors = None

    def text_lines(self):
        """(index, line) outside fenced blocks, inline code spans blanked."""
        for i, line in enumerate(self.lines):
            if not self.in_fence[i]:
                yield i, re.sub(r"(`+)(.+?)\1", lambda m: " " * len(m.group(0)), line)

    def anchors(self):
        if self._anchors is None:
            seen = {}
            out = set()
            lines = self.lines
            for i, line in enumerate(lines):
                if self.in_fence[i]:
                    continue
                for m in HTML_ID.finditer(line):
                    out.add(m.group(1)[1:-1])
                text = None
                m = ATX.match(line)
                if m:
                    text = m.group(2) or ""
                elif (i + 1 < len(lines) and line.strip() and not self.in_fence[i + 1]
                      and re.match(r"^ {0,3}(=+|-+)\s*$", lines[i + 1])
                      and not re.match(r"^\s*([-*+]|\d+[.)]|>|\|)", line)
                      and (i == 0 or not lines[i - 1].strip())):
                    text = line
                if text is None:
                    continue
                s = slug(text)
                n = seen.get(s, 0)
                seen[s] = n + 1
                out.add(s if n == 0 else f"{s}-{n}")
            self._anchors = out
        return self._anchors


def repo_files(root):
    for d, dirs, files in os.walk(root):
        dirs[:] = sorted(x for x in dirs if x not in SKIP_DIRS and not x.startswith(".")
                         and not os.path.exists(os.path.join(d, x, "CMakeCache.txt")))
        for f in sorted(files):
            yield os.path.join(d, f)


def select_files(root, exclude):
    """(fully checked files, link-checked files) under root."""
    full, links = [], []
    docs = os.path.join(root, "docs") + os.sep
    for p in repo_files(root):
        if not p.endswith(".md") or any(p.startswith(e + os.sep) for e in exclude):
            continue
        if p == os.path.join(root, "README.md") or p.startswith(docs):
            full.append(p)
        else:
            links.append(p)
    return full, links


def check_links(doc, root, docs_cache, problems):
    rel = os.path.relpath(doc.path, root)
    refs = []
    for i, line in doc.text_lines():
        for m in INLINE_LINK.finditer(line):
            refs.append((i, m.group(3), "image" if m.group(1) else "link"))
        m = REF_DEF.match(line)
        if m:
            refs.append((i, m.group(2), "link"))
        for m in HTML_ATTR.finditer(line):
            refs.append((i, m.group(2)[1:-1], "image" if m.group(1).lower() == "src" else "link"))
    for i, target, kind in refs:
        where = f"{rel}:{i + 1}"
        t = target[1:-1] if target.startswith("<") and target.endswith(">") else target
        if not t:
            problems.append(f"{where}: empty {kind} target")
            continue
        if SCHEME.match(t) or t.startswith("//"):
            continue  # external: not checked
        path, _, anchor = t.partition("#")
        path = urllib.parse.unquote(path.split("?")[0])
        if path:
            base = root if path.startswith("/") else os.path.dirname(doc.path)
            dest = os.path.normpath(os.path.join(base, path.lstrip("/")))
            if not (dest + os.sep).startswith(os.path.normpath(root) + os.sep):
                problems.append(f"{where}: broken {kind}: {target} leaves the repository")
                continue
            if not os.path.exists(dest):
                problems.append(f"{where}: broken {kind}: {target} ({os.path.relpath(dest, root)} does not exist)")
                continue
        else:
            dest = doc.path
        if anchor:
            if not dest.endswith(".md") or os.path.isdir(dest):
                continue  # anchors into code files (#L10) are not checked
            target_doc = docs_cache.get(dest) or docs_cache.setdefault(dest, Doc(dest))
            if urllib.parse.unquote(anchor).lower() not in target_doc.anchors():
                problems.append(f"{where}: broken anchor: {target} (no heading "
                                f"'#{anchor}' in {os.path.relpath(dest, root)})")


def check_blocks(doc, root, tests, commands, problems):
    rel = os.path.relpath(doc.path, root)
    if doc.unclosed is not None:
        problems.append(f"{rel}:{doc.unclosed + 1}: fenced block is never closed")
    for i, _, lang in doc.fences:
        where = f"{rel}:{i + 1}"
        if not lang:
            problems.append(f"{where}: fenced block without a language (use ```text for output)")
            continue
        if lang not in COMMAND_LANGS:
            continue
        prev = doc.lines[i - 1] if i > 0 else ""
        m = MARKER.match(prev)
        if not m:
            problems.append(f"{where}: ```{lang} block without a marker on the line before it "
                            "(<!-- example --> or <!-- tested-by: CTEST_NAME -->)")
            continue
        if m.group(1) == "example":
            if lang == "console":
                problems.append(f"{where}: a ```console block runs verbatim in a test: mark it "
                                "tested-by, or make it ```sh")
            continue
        for name in (n.strip() for n in m.group(2).split(",")):
            if tests is None:
                continue  # no build directory given
            if name not in tests:
                problems.append(f"{where}: tested-by: {name} is not a CTest test of the build")
            elif lang == "console" and os.path.abspath(doc.path) not in commands.get(name, ""):
                problems.append(f"{where}: tested-by: {name}, but that test's command does not "
                                f"name {rel}")


def ctest_tests(ctest, build_dir):
    """{name} and {name: command line} of the build's tests, from `ctest -N -V`."""
    out = subprocess.run([ctest, "--test-dir", build_dir, "-N", "-V"], capture_output=True,
                         text=True, timeout=120)
    if out.returncode != 0:
        raise RuntimeError(f"ctest -N failed ({out.returncode}): {out.stderr.strip()}")
    names, commands, by_number = set(), {}, {}
    for line in out.stdout.splitlines():
        m = re.match(r"^(\d+): Test command: (.*)$", line)
        if m:
            by_number[m.group(1)] = m.group(2)
            continue
        m = re.match(r"^\s*Test\s+#(\d+): (\S+)", line)
        if m:
            names.add(m.group(2))
            commands[m.group(2)] = by_number.get(m.group(1), "")
    if not names:
        raise RuntimeError(f"no tests listed by ctest in {build_dir}")
    return names, commands


def lint(root, exclude=(), tests=None, commands=None):
    root = os.path.abspath(root)
    full, links = select_files(root, [os.path.abspath(e) for e in exclude])
    problems, cache = [], {}
    for p in full + links:
        doc = cache.get(p) or cache.setdefault(p, Doc(p))
        check_links(doc, root, cache, problems)
        if p in full:
            check_blocks(doc, root, tests, commands or {}, problems)
    return len(full) + len(links), problems


def run(args):
    tests = commands = None
    if args.build_dir:
        try:
            tests, commands = ctest_tests(args.ctest, args.build_dir)
        except (OSError, RuntimeError, subprocess.TimeoutExpired) as e:
            print(f"docs_lint: cannot list the tests: {e}")
            return 1
    exclude = [os.path.join(args.root, "tests", "docs", "fixtures")]
    n, problems = lint(args.root, exclude, tests, commands)
    for p in problems:
        print(p)
    if tests is None:
        print("docs_lint: no --build-dir: tested-by names not checked")
    print(f"docs_lint: {n} files, {len(problems)} problems")
    return 1 if problems else 0


def selftest(fixtures):
    """The lint must pass fixtures/good and report exactly the EXPECT lines of fixtures/bad."""
    results = []  # (ok, message)

    def report(ok, message):
        results.append(ok)
        print(("ok   " if ok else "FAIL ") + message)

    fake_tests = {"known_test", "console_test"}
    # console_test's command names the fixtures' docs/api.md (as api_readme_curl names docs/api.md).
    fake_commands = {"known_test": "",
                     "console_test": " ".join(os.path.join(fixtures, k, "docs", "api.md")
                                              for k in ("good", "bad"))}
    _, good = lint(os.path.join(fixtures, "good"), (), fake_tests, fake_commands)
    report(not good, "good fixture: no problems" + "".join("\n  " + p for p in good))
    bad_root = os.path.join(fixtures, "bad")
    _, bad = lint(bad_root, (), fake_tests, fake_commands)
    # "<!-- EXPECT: text -->" expects a problem on its own line, "EXPECT+N" / "EXPECT-N" N lines
    # below / above.
    expected = []
    for p in sum(select_files(bad_root, []), []):
        rel = os.path.relpath(p, bad_root)
        with open(p, encoding="utf-8") as f:
            for i, line in enumerate(f.read().split("\n")):
                for m in re.finditer(r"EXPECT([+-]\d+)?: (.*?)\s*-->", line):
                    expected.append((f"{rel}:{i + 1 + int(m.group(1) or 0)}:", m.group(2)))
    for where, text in expected:
        report(any(p.startswith(where) and text in p for p in bad), f"bad fixture {where} {text}")
    for p in bad:
        if not any(p.startswith(w) and t in p for w, t in expected):
            report(False, f"bad fixture: unexpected problem: {p}")
    # The command line exits 1 on a broken link and 0 on the good fixture.
    me = os.path.abspath(__file__)
    with tempfile.TemporaryDirectory() as d:
        with open(os.path.join(d, "README.md"), "w", encoding="utf-8") as f:
            f.write("# Title\n\nSee [the guide](docs/missing.md).\n")
        r = subprocess.run([sys.executable, me, "--root", d], capture_output=True, text=True)
        report(r.returncode == 1 and "README.md:3: broken link: docs/missing.md" in r.stdout,
               f"command line: a broken link exits 1 (exit {r.returncode}: {r.stdout.strip()})")
    r = subprocess.run([sys.executable, me, "--root", os.path.join(fixtures, "good")],
                       capture_output=True, text=True)
    report(r.returncode == 0, f"command line: the good fixture exits 0 (exit {r.returncode})")
    failed = results.count(False)
    print(f"docs_lint selftest: {len(results) - failed} passed, {failed} failed")
    return 1 if failed else 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", help="source tree")
    ap.add_argument("--build-dir", help="CMake build directory whose tests tested-by may name")
    ap.add_argument("--ctest", default="ctest", help="the ctest program")
    ap.add_argument("--selftest", metavar="FIXTURES", help="run the self-test on this folder")
    args = ap.parse_args()
    if args.selftest:
        return selftest(os.path.abspath(args.selftest))
    if not args.root:
        ap.error("--root is required")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
