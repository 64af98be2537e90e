"""Fuzzing the command line: every mutated argument vector ends in exit code 0, 1 or 2, the last
with one `spacetime: error:` line, and changes nothing but the output it asked for.

For each subcommand of `spacetime` (read from `spacetime.cli.commands.build_parser`, so that new options
are fuzzed as they come), a cheap valid argument vector is mutated by hypothesis: an option's value
replaced by a bad one of its type (text for numbers, NaN, infinities, 10**9, 2**70, negative and
out-of-range ports, empty strings), odd paths (under a file, too long, /proc/..., /dev/null, a
user's existing file or folder, a folder that is no results folder), values left out, options
dropped, repeated, borrowed from another subcommand or made up. Each vector runs through
`spacetime.cli.commands.main` in a worker process bounded in memory and time (tests/fuzz_harness.py).

What must hold: exit code 0 or 1 (success, a solve that did not converge), or 2 with exactly one
stderr line `spacetime: error: ...`; no traceback, no signal, no hang; no file created, changed or
deleted outside the output asked for (--out, the results folder given to `report`; nothing at all
when refused), and no process left running. The commands are kept bounded by options every vector
ends with (PROTECTED: two solver iterations, --serial, no browser, the simulator only for
bifurcation); `view` serves until Ctrl+C, which the worker presses once it serves.

SPACETIME_FUZZ_CASES=10 runs ten times as many cases (locally; CI keeps the default).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shlex
import shutil

import pytest
from hypothesis import HealthCheck, given, settings, strategies as hs

import fuzz_harness as fh
from conftest import FUZZ_REPORTS
from spacetime.cli.commands import build_parser, main

CLI_SECONDS = 60.0  # time limit of one command (the slowest valid ones, report and bifurcation, take 5-20 s)
SERVE_SECONDS = 1.0  # how long `view` serves before the worker presses Ctrl+C

# Valid, cheap vectors: {work} is the case's working folder, {results} a results folder copied
# into it, {sentinel} a folder of user files, {port} a free web port of the worker.
BASES = {
    "solve": ["solve", "passive-step", "--out", "{work}/out", "--no-report"],
    "simulate": ["simulate", "passive-walker", "--steps", "3", "--out", "{work}/out", "--no-report"],
    "report": ["report", "{results}", "--steps", "1"],
    "view": ["view", "{results}", "--port", "{port}", "--steps", "1"],
    "demo": ["demo", "--q", "10", "20", "--v", "0", "0"],
    "sweep": ["sweep", "passive-step", "--param", "slope=0.04,0.05", "--out", "{work}/out", "--no-stability", "--quiet"],
    "search": ["search", "passive-step", "--starts", "2", "--out", "{work}/out", "--no-stability", "--quiet"],
    "bifurcation": ["bifurcation", "--slopes-deg", "3,3.1", "--transient", "2", "--recorded", "2", "--out",
                    "{work}/out", "--quiet"],
    "problems": ["problems"],
    "robots": ["robots"],
    "schema": ["schema", "--out", "{work}/schema.json"],
    "": [],  # no subcommand
}
# Appended to every vector of the command (argparse: the last value wins, so these bound the run).
PROTECTED = {
    "solve": ["--solver-option", "max_iter=2"],
    "view": ["--no-browser"],
    "sweep": ["--serial", "--set", "ipopt.max_iter=2"],
    "search": ["--serial", "--set", "ipopt.max_iter=2"],
    "bifurcation": ["--serial", "--no-optimizer"],
}
# Added when the vector lacks the option: the defaults would make a valid run take minutes
# (bifurcation: 34 slopes, 300 transient steps each), which a time limit would report as a hang.
DEFAULTS = {"bifurcation": {"--slopes-deg": ["3,3.1"], "--transient": ["2"], "--recorded": ["2"]}}
# Cases per subcommand (CI); SPACETIME_FUZZ_CASES scales them. The costly valid runs get fewer.
COUNTS = {"solve": 12, "simulate": 8, "report": 5, "view": 5, "demo": 10, "sweep": 6, "search": 8,
          "bifurcation": 4, "problems": 3, "robots": 3, "schema": 6, "": 4}

# Numbers: absurd ones, which must be refused at once, not merely large ones (10**5 simulated steps
# are a valid, slow run).
INTEGERS = ["0", "1", "-1", "2", "1000000000", str(2**70), f"-{2**70}", "1.5", "abc", "", "0x10", "1e3", " 3", "٣"]
PORTS = ["-1", "0", "1", "-7000", "65535", "65536", "70000", str(2**70), "abc", ""]
FLOATS = ["nan", "inf", "-inf", "1e309", "-1e308", "0", "-0", "1e-320", "abc", "", "90", "-90", "89.99999", "1e6",
          "1,5", "0x1p3"]
PATHS = ["{sentinel}/precious.txt", "{sentinel}/precious.txt/sub", "{sentinel}/photos", "{sentinel}/old-results",
         "{sentinel}/problem.toml", "{work}/" + "a" * 300, "{work}/" + "d/" * 2100, "/proc/self/status",
         "/proc/self/nonexistent/out", "/dev/null", "", ".", "{work}/missing/deep/x", "~/out", "{results}",
         "{work}/x\ny", "{work}/-dash", "{work}/ümlaut", "{results}/result.json", "{results}/trajectory.csv"]
OUTPUT_PATHS = [p for p in PATHS if p not in ("/dev/null", "/proc/self/status")]  # never hand a system file as --out
STRINGS = ["", "abc", "-", "--", "nan", "=", "a=b", "max_iter=", "=5", "linear_solver=ma57", "linear_solver=ma97", "linear_solver=mumps",
           "tol=nan", "output_file={sentinel}/precious.txt", "output_file=ipopt.out", "print_level=12",
           "max_iter=1e9", "max_iter=-1", "slope=", "slope=1:2:0", "slope=0:1:1000000000", "slope=a", "nodes=4.5",
           "nodes=1000000000", "joint_range[hip_joint].upper_deg=1e308", "no_such=1", "1:2:3:4", "3,", ":", "nan:1:3",
           "tcp://127.0.0.1:1", "tcp://256.0.0.1:99999", "tls://x", "ipopt.output_file={sentinel}/precious.txt",
           "trapezoidal", "hermite-simpson", "multiple-shooting", "finite-differences", "witkin-kass", "sqpmethod",
           "free-flyer", "fixed", "revolute-y", "no-such", "grid", "solo12", "downhill-walk", "lift-box",
           "leg-length-discrepancy", "passive-walker", "é\u202e"]
JUNK_OPTIONS = ["--no-such-option", "--", "-x", "--out=", "--steps=", "--help", "--solver-option=max_iter=2=3"]
# Weighted: most cases change one value, so that most reach the command itself, not only argparse.
MUTATIONS = ["value"] * 5 + ["insert known"] * 3 + ["drop", "drop value", "repeat", "insert other", "insert junk",
                                                     "positional", "swap command"]
OUTPUT_OPTIONS = ("--out", "-o", "--resume")
SOLVING = (["solve"], ["sweep"], ["search"])  # run in a forked child, whose exit is seen: HSL solvers crash there


def parser_options() -> dict[str, dict[str, argparse.Action]]:
    """command -> option string -> its argparse action, for every subcommand of the real parser."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found = {"": {a.option_strings[-1]: a for a in parser._actions if a.option_strings}}
    for name, command in sub.choices.items():
        found[name] = {a.option_strings[-1]: a for a in command._actions if a.option_strings}
    return found


OPTIONS = parser_options()
ALL_OPTIONS = sorted({option for options in OPTIONS.values() for option in options})


def values_for(option: str, action: argparse.Action | None) -> list[str]:
    if option in OUTPUT_OPTIONS:
        return OUTPUT_PATHS
    if "port" in option:
        return PORTS
    if action is not None and action.type is int:
        return INTEGERS + STRINGS[:3]
    if action is not None and action.type is float:
        return FLOATS + STRINGS[:3]
    if action is not None and action.choices:
        return [*map(str, action.choices), *STRINGS[:5]]
    return STRINGS + PATHS


def takes_value(action: argparse.Action | None) -> bool:
    return action is None or action.nargs != 0


def groups(argv: list[str], command: str) -> list[list[str]]:
    """The vector cut into groups: the command, positionals, and each option with its values."""
    cut: list[list[str]] = []
    for word in argv:
        if word.startswith("--") and word in OPTIONS.get(command, {}) or not cut or word == command:
            cut.append([word])
        elif cut[-1][0].startswith("--") and takes_value(OPTIONS.get(command, {}).get(cut[-1][0])):
            cut[-1].append(word)
        else:
            cut.append([word])
    return cut


def mutate(command: str, argv: list[str], draw) -> tuple[list[str], str]:
    kind = draw(hs.sampled_from(MUTATIONS))
    cut = groups(argv, command)
    first = 1 if command else 0  # the command word itself stays, except for "swap command"
    options = OPTIONS.get(command, {})
    if kind == "value" and len(cut) > first:
        index = draw(hs.integers(first, len(cut) - 1))
        group = cut[index]
        if group[0].startswith("--") and len(group) > 1:
            value_index = draw(hs.integers(1, len(group) - 1))
            group[value_index] = draw(hs.sampled_from(values_for(group[0], options.get(group[0]))))
            what = f"{group[0]} value {value_index} = {group[value_index]!r}"
        else:
            group[0] = draw(hs.sampled_from(PATHS + STRINGS))
            what = f"positional {index} = {group[0]!r}"
        return [w for g in cut for w in g], what
    if kind == "drop" and len(cut) > first:
        index = draw(hs.integers(first, len(cut) - 1))
        dropped = cut.pop(index)
        return [w for g in cut for w in g], f"drop {' '.join(dropped)!r}"
    if kind == "drop value":
        valued = [i for i, g in enumerate(cut) if g[0].startswith("--") and len(g) > 1]
        if valued:
            index = draw(hs.sampled_from(valued))
            cut[index] = cut[index][:1]
            return [w for g in cut for w in g], f"{cut[index][0]} without its value"
    if kind == "repeat" and len(cut) > first:
        index = draw(hs.integers(first, len(cut) - 1))
        group = list(cut[index])
        if len(group) > 1:
            group[-1] = draw(hs.sampled_from(values_for(group[0], options.get(group[0]))))
        cut.insert(index + 1, group)
        return [w for g in cut for w in g], f"repeat {' '.join(group)!r}"
    if kind in ("insert known", "insert other", "insert junk"):
        if kind == "insert known" and options:
            option = draw(hs.sampled_from(sorted(options)))
        elif kind == "insert other":
            option = draw(hs.sampled_from(ALL_OPTIONS))
        else:
            option = draw(hs.sampled_from(JUNK_OPTIONS))
        action = options.get(option)
        group = [option]
        if takes_value(action) and option.startswith("--") and "=" not in option and option != "--":
            count = 1 if action is None or action.nargs in (None, "?") else draw(hs.integers(0, 3))
            group += [draw(hs.sampled_from(values_for(option, action))) for _ in range(count)]
        index = draw(hs.integers(first, len(cut)))
        cut.insert(index, group)
        return [w for g in cut for w in g], f"insert {' '.join(group)!r}"
    if kind == "swap command" and command:
        other = draw(hs.sampled_from(sorted(c for c in BASES if c and c != command)))
        return [other, *argv[1:]], f"command {command} -> {other}"
    # "positional", and every kind that found nothing to change: a word inserted
    word = draw(hs.sampled_from(PATHS + STRINGS))
    index = draw(hs.integers(first, len(cut)))
    cut.insert(index, [word])
    return [w for g in cut for w in g], f"insert positional {word!r}"


def generate_cases() -> list[tuple[str, list[str], list[str]]]:
    """(command, mutations in words, argv with placeholders): COUNTS[command] distinct ones each,
    from one derandomized hypothesis run (the same cases every run)."""
    wanted = {command: fh.scaled_count(count) for command, count in COUNTS.items()}
    found: dict[str, list[tuple[str, list[str], list[str]]]] = {command: [] for command in BASES}

    weighted = [command for command in BASES for _ in range(COUNTS[command])]  # drawn as often as wanted

    @settings(max_examples=10 * sum(wanted.values()) + 100, derandomize=True, database=None, deadline=None,
              suppress_health_check=list(HealthCheck))
    @given(data=hs.data())
    def generate(data):
        command = data.draw(hs.sampled_from(weighted), label="command")
        argv, done = list(BASES[command]), []
        for _ in range(data.draw(hs.sampled_from([1, 1, 1, 2]), label="mutations")):
            argv, what = mutate(argv[0] if argv and argv[0] in BASES else "", argv, data.draw)
            if what:
                done.append(what if len(what) < 160 else f"{what[:100]}...({len(what)} characters)")
        now = argv[0] if argv else ""
        final = argv + [word for option, value in DEFAULTS.get(now, {}).items()
                        if not any(w == option or w.startswith(option + "=") for w in argv)
                        for word in (option, *value)] + PROTECTED.get(now, [])
        if done and all(final != f for _, _, f in found[command]) and len(found[command]) < wanted[command]:
            found[command].append((command, done, final))

    generate()
    return [case for command in BASES for case in found[command]]


@pytest.fixture(scope="module")
def results_folder(tmp_path_factory) -> pathlib.Path:
    """A small results folder (three simulated steps) that report and view cases get a copy of."""
    folder = tmp_path_factory.mktemp("fuzz-cli-results") / "walk"
    assert main(["simulate", "passive-walker", "--steps", "3", "--out", str(folder), "--no-report", "--quiet"]) == 0
    return folder


def prepare_with(results: pathlib.Path):
    def prepare(case, work: pathlib.Path, places: dict):
        _, _, argv = case
        copy_of_results = work / "walk"
        shutil.copytree(results, copy_of_results)
        port = str(7100 + 40 * int(places["area"].name.removeprefix("worker")))
        words = [w.replace("{work}", str(work)).replace("{results}", str(copy_of_results))
                 .replace("{sentinel}", str(places["sentinel"])).replace("{port}", port) for w in argv]
        allowed = [work / "results"]  # the default output folder, results/NAME-TIMESTAMP
        for index, word in enumerate(words[:-1]):
            if word in OUTPUT_OPTIONS or word.startswith("--out="):
                target = words[index + 1] if word in OUTPUT_OPTIONS else word.removeprefix("--out=")
                target = pathlib.Path(work, target) if target else work  # relative to the working folder
                allowed += [target, target.with_name(target.name + ".checkpoint.npz")]
        if words[:1] == ["report"]:  # report writes into the results folder it is given
            allowed += [pathlib.Path(work, word) for word in words[1:] if word and not word.startswith("-")]
        if any(w.startswith("output_file=") for w in words):
            pass  # a file-valued solver option is not an asked output: IPOPT writing there is a finding
        request = {"kind": "cli", "argv": words, "seconds": CLI_SECONDS, "fresh": words[:1] in SOLVING,
                   "interrupt_serving": SERVE_SECONDS if words[:1] == ["view"] else None}
        return request, allowed

    return prepare


def shown(word: str) -> str:
    return word if len(word) < 80 else f"{word[:30]}...({len(word)} characters)...{word[-15:]}"


def describe(case) -> str:
    command, done, argv = case
    return (f"  {command or '(no command)'}: {'; '.join(done)}\n    spacetime "
            + " ".join(shlex.quote(shown(w)) for w in argv))


def size(case) -> tuple:
    return (len(case[1]), len(case[2]), sum(map(len, case[2])))


@pytest.mark.slow
def test_mutated_command_lines_exit_cleanly(results_folder, tmp_path_factory):
    cases = generate_cases()
    assert {command for command, _, _ in cases} == set(BASES)  # a mutated vector for every subcommand
    pool = fh.Pool(tmp_path_factory.mktemp("fuzz-cli"))
    outcomes = pool.run(cases, prepare_with(results_folder))
    counts = fh.tally(outcomes)
    counts["worker seconds"] = round(sum(o.seconds for o in outcomes))
    failures = fh.distinct_failures(outcomes, describe, size)
    FUZZ_REPORTS["command line"] = {**counts, "subcommands": len(BASES), "failure classes": len(failures)}
    report = "\n".join(failures)
    if failures:
        print(f"\nCommand-line fuzz: {len(failures)} failure classes\n{report}")
    assert counts["accepted"] > 0.1 * counts["tried"] and counts["refused"] > 0.3 * counts["tried"], counts
    assert not pool.data_changes(), pool.data_changes()
    assert not failures, f"{len(failures)} failure classes ({json.dumps(counts)}):\n{report}"


def test_every_subcommand_is_fuzzed():
    """A subcommand added to the parser without a base vector here would go unfuzzed."""
    assert set(OPTIONS) - {""} <= set(BASES), set(OPTIONS) - set(BASES)
