#!/usr/bin/env python3
"""The docs match the programs: README's programs table lists every program built, and every
option the docs quote for one of them is one its --help lists.

The table: the rows of README.md's "Programs" section name exactly the programs in BIN, less
the tests' own helpers. The options: runs each program in BIN with --help (each must exit 0 and
list its options), then reads README.md
and docs/*.md: in every code span and code block, a command line that names one of the programs
(`excavator_bench --case 1 --then 2`, a line of a shell block) quotes the options after the name,
up to the end of that command (a pipe, `;`, `&&`, `||`, a closing backtick, or the next line
unless it ends in a backslash). Each such option must appear in the program's --help. Options of
other commands (cmake, ctest, bash scripts) are not ours and not checked.

usage: docs_match_programs.py BIN REPO
Exit status: 0 all match, 1 something does not (each named, with file and line), 2 bad use.
"""
import pathlib
import re
import subprocess
import sys

# Built beside the programs for the tests alone: not in the table, no --help required.
TEST_HELPERS = {"canlog_check", "canlog_gen", "canlog_sample", "dbc_probe", "protocol_dump", "udp_bus_node_test"}
# In the table, with a help of its own: Google Benchmark's (its flags are --benchmark_*).
OWN_HELP = {"benchmark_firmware"}
OPTION = re.compile(r"(?<![\w-])(--[a-z][a-z0-9-]*)")
COMMAND_END = re.compile(r"\||;|&&|\|\||`")


def help_options(program: pathlib.Path) -> set:
    r = subprocess.run([str(program), "--help"], capture_output=True, text=True, timeout=30)
    if r.returncode != 0:
        raise RuntimeError(f"{program.name} --help exited {r.returncode}: {r.stderr.strip()[:200]}")
    found = set(OPTION.findall(r.stdout))
    if "--help" not in found:
        raise RuntimeError(f"{program.name} --help does not list --help: not a help text")
    return found


def spans(paragraph: list):
    """(line number, code span) of a prose paragraph: [(number, line)], a span may cross lines."""
    text = "\n".join(line for _, line in paragraph)
    for m in re.finditer(r"`([^`]+)`", text):
        yield paragraph[0][0] + text.count("\n", 0, m.start()), m.group(1).replace("\n", " ")


def code_fragments(text: str):
    """(line number, code) for each line of a code block (continuation lines joined) and each code span."""
    in_fence = False
    pending, pending_line = "", 0
    paragraph = []
    for number, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("```"):
            in_fence = not in_fence
            continue
        is_block = in_fence or line.startswith("    ") or line.startswith("\t")
        if is_block:
            code = line.strip()
            if pending:
                code, number = pending + " " + code, pending_line
            if code.endswith("\\"):
                pending, pending_line = code[:-1], number
                continue
            pending = ""
            yield number, code
        elif line.strip():
            paragraph.append((number, line))
            continue
        yield from spans(paragraph)
        paragraph = []
    yield from spans(paragraph)


def quoted(code: str, programs: set):
    """(program, option) for each option after one of our program names, within its command."""
    for segment in COMMAND_END.split(code):
        words = segment.split()
        owner = None
        for w in words:
            name = pathlib.PurePath(w).name  # build/default/bin/excavator_sim, $bin/canplay
            if name in programs:
                owner = name
                continue
            if owner:
                for opt in OPTION.findall(w.split("=")[0]):
                    yield owner, opt


def table_programs(readme: str) -> list:
    """(line number, name) of each row of the README's programs table."""
    rows, inside = [], False
    for number, line in enumerate(readme.splitlines(), 1):
        if line.startswith("#"):
            inside = line.lstrip("#").strip() == "Programs"
            continue
        m = re.match(r"\|\s*`([\w.-]+)`\s*\|", line) if inside else None
        if m:
            rows.append((number, m.group(1)))
    return rows


def main() -> int:
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    bin_dir, repo = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    built = sorted(p for p in bin_dir.iterdir()
                   if p.is_file() and p.stat().st_mode & 0o111 and not p.name.startswith(("test_", "fuzz_")) and p.name not in TEST_HELPERS)
    table = table_programs((repo / "README.md").read_text())
    named = {name for _, name in table}
    broken = [f"README.md: the programs table lacks {p.name}" for p in built if p.name not in named]
    broken += [f"README.md:{n}: the programs table names {name}, which is not built" for n, name in table
               if name not in {p.name for p in built}]
    programs = {}
    for p in built:
        if p.name in OWN_HELP:
            continue
        try:
            programs[p.name] = help_options(p)
        except (RuntimeError, subprocess.TimeoutExpired) as e:
            broken.append(f"{p.name}: no true --help: {e}")
    docs = [repo / "README.md"] + sorted((repo / "docs").glob("*.md"))
    checked, missing = 0, []
    for doc in docs:
        for number, code in code_fragments(doc.read_text()):
            for program, opt in quoted(code, set(programs)):
                checked += 1
                if opt not in programs[program]:
                    missing.append(f"{doc.relative_to(repo)}:{number}: {program} has no {opt} (its --help lists none)")
    print(f"programs table: {len(table)} rows, {len(built)} programs built")
    print(f"{len(programs)} programs' --help read ({', '.join(programs)}); {checked} quoted options in {len(docs)} docs checked")
    for m in broken + missing:
        print("FAIL: " + m)
    return 1 if broken or missing else 0


if __name__ == "__main__":
    sys.exit(main())
