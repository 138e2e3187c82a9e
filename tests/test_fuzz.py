"""Fuzz tests of the scenario loader and the command line.

Thousands of generated inputs (a seeded ``random.Random`` in loops, so a failure names its seed and
case number and reruns exactly): mutations of scenarios/csa.yaml (deleted keys, swapped types, 1e308,
-1e308, .nan, .inf, negative, zero, strings, lists, nested mappings, huge integers), text-level
mutations (flipped, inserted and deleted characters, duplicated lines and keys, aliases, tags),
random bytes, empty and deeply nested documents, alias bombs, very long strings and unicode.

The contract: ``parse_scenario`` / ``load_scenario`` return a Scenario or raise ScenarioError, never
anything else (no wall-clock limits: the inputs that could explode, alias bombs and deep nesting,
are refused by rule and tested below; speed belongs to ``make bench``); ``cdpm_nlp.cli.main.main`` returns 0/1/2/3, and on 2 prints exactly one
stderr line starting 'cdpm-nlp: error:' (never a traceback).

Bugs it found in src/ are fixed; each keeps a regression test below.
"""
from __future__ import annotations

import copy
import os
import random
import sys
import traceback
import warnings
from pathlib import Path

import pytest
import yaml

from cdpm_nlp import Scenario, ScenarioError
from cdpm_nlp.cli.main import main
from cdpm_nlp.model.scenario import load_scenario, parse_scenario

from .conftest import HANG_GUARD_S, SCENARIOS

CSA = SCENARIOS / "csa.yaml"
CSB = SCENARIOS / "csb.yaml"
CSA_TEXT = CSA.read_text(encoding="utf-8")
CSA_DOC = yaml.safe_load(CSA_TEXT)
HUGE_SPAN = CSA_TEXT.replace("[0.0, 0.0]", "[-1e308, 0.0]").replace("[2.0, 0.0]", "[1e308, 0.0]")
SEED = int(os.environ.get("CDPM_FUZZ_SEED", "20261212"))


# ------------------------------------------------------------------------------------ known src bugs
def _frames(exc: BaseException) -> list[str]:
    return [f.filename.replace(os.sep, "/") for f in traceback.extract_tb(exc.__traceback__)]


def known_bug(exc: BaseException) -> str | None:
    """The reported, still open bug an exception is an instance of, or None. The bugs found by this
    fuzz test (LOADER-1: PyYAML constructor errors; IK-CRASH: an empty box of bounds; CLI-WARN:
    overflowing coordinates; CLI-NEG-EXP: -1e0 read as a flag) are fixed, and their regression tests
    below must pass, so no exception is excused any more."""
    del exc
    return None


class Outcomes:
    """Collects unexpected outcomes so one run reports all of them (with seed and case number)."""

    def __init__(self, what: str) -> None:
        self.what = what
        self.bad: list[str] = []
        self.known: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.n = 0

    def count(self, key: str) -> None:
        self.counts[key] = self.counts.get(key, 0) + 1

    def unexpected(self, case: str, exc: BaseException | None, text: str) -> None:
        tag = known_bug(exc) if exc is not None else None
        if tag is not None:
            self.known[tag] = self.known.get(tag, 0) + 1
            return
        detail = f"{type(exc).__name__}: {exc}" if exc is not None else ""
        self.bad.append(f"{case}: {detail} {text}"[:600])

    def check(self, minimum: int) -> None:
        print(f"{self.what}: {self.n} cases, outcomes {self.counts}, known-bug hits {self.known}")
        assert self.n >= minimum, f"only {self.n} {self.what} cases"
        assert not self.bad, f"{len(self.bad)} of {self.n} {self.what} cases broke the contract " \
                             f"(seed {SEED}); first ones:\n" + "\n".join(self.bad[:8])


def parse_checked(text: str, out: Outcomes, case: str) -> Scenario | None:
    out.n += 1
    try:
        sc = parse_scenario(text)
        assert isinstance(sc, Scenario)
        out.count("ok")
        return sc
    except ScenarioError as exc:
        out.count("ScenarioError")
        msg = str(exc)
        if "\n" in msg or "Traceback" in msg:
            out.unexpected(case, None, f"multi-line ScenarioError {msg[:200]!r}")
    except RecursionError as exc:  # would crash the CLI with a traceback
        out.unexpected(case, exc, "")
    except Exception as exc:  # noqa: BLE001 - the point of the test
        out.unexpected(case, exc, f"input {text[:160]!r}")
    return None


# ------------------------------------------------------------------------------ document mutations
def huge_int(rng: random.Random) -> int:
    return int("9" * rng.choice([20, 309, 400, 1000]))


def weird_values(rng: random.Random):
    """Replacement values of every YAML type and many magnitudes."""
    return rng.choice([
        1e308, -1e308, 1.7976931348623157e308, 5e-324, -5e-324, float("nan"), float("inf"), float("-inf"),
        0, 0.0, -0.0, -1, -1.5, 1, 2, 3, 1e-300, 1e300, 10 ** 30, -10 ** 30, huge_int(rng),
        "", "abc", "1.0", "nan", ".inf", "0x10", "yes", "null", "~", " ", "\t", "é", "名前", "🤖" * 5,
        "x" * rng.choice([201, 5000]), "\u202e\u200b", "a\nb", "'quoted'", "- dash", "key: value",
        [], [1], [1, 2], [1, 2, 3], ["a", "b"], [None, None], [[1, 2], [3, 4]], [float("nan"), 1.0],
        {}, {"a": 1}, {"mass": 1.0}, {"anchor": [0, 0]}, {"x": [0, 1, 2], "y": [0, 1, 2]},
        None, True, False, b"bytes", {1: 2}, {"nested": {"deeper": {"deepest": [1, {"a": None}]}}},
    ])


def paths(doc, prefix=()):
    """Every (container, key) location in a document."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append(prefix + (k,))
            out += paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append(prefix + (i,))
            out += paths(v, prefix + (i,))
    return out


def get_parent(doc, path):
    for k in path[:-1]:
        doc = doc[k]
    return doc


KEY_POOL = ["name", "description", "gravity", "end_effector", "cable_defaults", "cables", "inverse",
            "targets", "workspace", "reference", "mass", "anchor", "EA", "mass_per_length", "max_tension",
            "min_tension", "lambda_max", "lambda0", "objective", "max_strain", "min_tension_ratio", "fixed",
            "x", "y", "bogus", "", "Ωmega", 1, 2, 0, -1, 3.5, True, None]


def mutate_doc(doc, rng: random.Random):
    doc = copy.deepcopy(doc)
    for _ in range(rng.choice([1, 1, 1, 2, 3, 5])):
        locs = paths(doc)
        if not locs:
            return weird_values(rng)
        path = rng.choice(locs)
        parent = get_parent(doc, path)
        key = path[-1]
        op = rng.random()
        if op < 0.25:  # delete
            del parent[key]
        elif op < 0.7:  # swap the value for another type / magnitude
            parent[key] = weird_values(rng)
        elif op < 0.8 and isinstance(parent, dict):  # add an unknown or misplaced key
            parent[rng.choice(KEY_POOL)] = weird_values(rng)
        elif op < 0.85 and isinstance(parent, list):  # grow or shrink a list
            if rng.random() < 0.5:
                parent.append(copy.deepcopy(parent[key]))
            else:
                parent[:] = parent[: rng.randrange(0, len(parent) + 1)]
        elif op < 0.92:  # wrap in a list or mapping
            parent[key] = [parent[key]] if rng.random() < 0.5 else {"wrapped": parent[key]}
        else:  # negate or scale a number
            v = parent[key]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                parent[key] = rng.choice([-v, v * 1e300, v * 1e-300, v + 0.5, 0])
    return doc


def dump(doc, rng: random.Random) -> str:
    style = rng.choice([None, True, False])
    try:
        return yaml.safe_dump(doc, default_flow_style=style, allow_unicode=rng.random() < 0.5, sort_keys=False)
    except yaml.YAMLError:  # e.g. bytes keys: dump with the full dumper's repr instead
        return repr(doc)


TEXT_SNIPPETS = [
    "&a ", "*a", "<<: *a\n", "!!str ", "!!int ", "!!float ", "!!bool ", "!!null ", "!!binary ", "!!set ",
    "!!python/object:os.system ", "!!timestamp ", "? ", ": ", "- ", "{", "}", "[", "]", ",", "#", "|\n", ">\n",
    "\t", "\n", "\r\n", "'", '"', "\\", "%YAML 1.2\n", "---\n", "...\n", "\ufeff", "\x85", "\u2028", "é", "\x07",
    ".nan", ".inf", "-.inf", "1e400", "0x1F", "0o17", "0b101", "1_000", "190:20:30", "2001-12-14", "~", "null",
]


def mutate_text(text: str, rng: random.Random) -> str:
    for _ in range(rng.choice([1, 2, 4, 8])):
        op = rng.random()
        i = rng.randrange(0, len(text) + 1) if text else 0
        if op < 0.3:
            text = text[:i] + rng.choice(TEXT_SNIPPETS) + text[i:]
        elif op < 0.45 and text:  # delete a span
            j = min(len(text), i + rng.randrange(1, 20))
            text = text[:i] + text[j:]
        elif op < 0.6 and text:  # replace a character with a random code point
            cp = rng.choice([rng.randrange(0x20, 0x7F), rng.randrange(0, 0x20), rng.randrange(0x80, 0x800),
                             rng.randrange(0x800, 0xD800), rng.randrange(0xE000, 0x110000)])
            text = text[:i] + chr(cp) + text[i + 1:]
        elif op < 0.75:  # duplicate a line (duplicated keys)
            lines = text.splitlines(keepends=True)
            if lines:
                k = rng.randrange(len(lines))
                lines.insert(k, lines[k])
                text = "".join(lines)
        elif op < 0.85:  # truncate
            text = text[:i]
        else:  # swap two lines
            lines = text.splitlines(keepends=True)
            if len(lines) > 1:
                a, b = rng.randrange(len(lines)), rng.randrange(len(lines))
                lines[a], lines[b] = lines[b], lines[a]
                text = "".join(lines)
    return text


def special_documents() -> list[tuple[str, str]]:
    """Hand-made hostile documents."""
    laughs = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
    for k in "bcdefghi":
        prev = chr(ord(k) - 1)
        laughs += f"{k}: &{k} [*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev},*{prev}]\n"
    csa_alias = CSA_TEXT.replace("cable_defaults: {EA: 628.319, mass_per_length: 1.12e-3}",
                                 "cable_defaults: &d {EA: 628.319, mass_per_length: 1.12e-3}")
    csa_alias = csa_alias.replace("  - {anchor: [1.0, 0.0]}", "  - {<<: *d, anchor: [1.0, 0.0]}")
    docs = [
        ("huge span", HUGE_SPAN), ("empty", ""), ("blank", "   \n\n\t\n"), ("comment", "# nothing here\n"), ("null", "~\n"), ("null2", "null"),
        ("scalar", "42\n"), ("string", "hello\n"), ("list", "- 1\n- 2\n"), ("bom", "\ufeff" + CSA_TEXT),
        ("crlf", CSA_TEXT.replace("\n", "\r\n")), ("two documents", CSA_TEXT + "\n---\n" + CSA_TEXT),
        ("document end", CSA_TEXT + "\n...\n"), ("yaml directive", "%YAML 1.1\n---\n" + CSA_TEXT),
        ("billion laughs", laughs), ("alias merge", csa_alias), ("self alias", "a: &a [*a]\n"),
        ("deep list", "[" * 20000 + "]" * 20000), ("deep map", "{a: " * 5000 + "1" + "}" * 5000),
        ("deep block", "".join("  " * i + "a:\n" for i in range(3000)) + "  " * 3000 + "1\n"),
        ("deep in cables", CSA_TEXT.replace("{anchor: [0.0, 0.0]}", "{anchor: " + "[" * 3000 + "]" * 3000 + "}")),
        ("unclosed", "{a: [1, 2"), ("tab indent", "a:\n\tb: 1\n"), ("nul", CSA_TEXT + "\x00"),
        ("long name", "name: " + "n" * 1_000_000 + "\n" + CSA_TEXT.split("\n", 6)[-1]),
        ("long key", "k" * 100_000 + ": 1\n"), ("long value", "description: " + "é" * 300_000 + "\n"),
        ("many cables", CSA_TEXT.split("cables:")[0] + "cables:\n" + "".join(
            f"  - {{anchor: [{i}.0, 0.0]}}\n" for i in range(100))),
        ("many keys", "".join(f"k{i}: {i}\n" for i in range(20000))),
        ("unicode keys", "名前: CSA\nгравитация: 9.81\n"), ("rtl", "name: \u202eAS\u202c\n"),
        ("surrogate escape", 'name: "\\ud800"\n' + CSA_TEXT.split("\n", 6)[-1]),
        ("control escape", 'name: "\\x07\\x1b[31m"\n' + CSA_TEXT.split("\n", 6)[-1]),
        ("nan key", ".nan: 1\n"), ("dup nan keys", ".nan: 1\n.nan: 2\n"), ("dup keys", CSA_TEXT + "name: again\n"),
        ("dup nested", CSA_TEXT.replace("{mass: 5.326e-2}", "{mass: 5.326e-2, mass: 1}")),
        ("complex key", "? [a, b]\n: 1\n"), ("dict key", "? {a: 1}\n: 1\n"), ("int key", "1: 2\n"),
        ("bool key", "yes: 2\n"), ("null key", "~: 2\n"), ("set", "!!set {a, b}\n"), ("omap", "!!omap [a: 1]\n"),
        ("python tag", "!!python/object/apply:os.system [echo hi]\n"), ("local tag", "!foo bar\n"),
        ("binary", "name: !!binary aGVsbG8=\n"), ("huge exponent", CSA_TEXT.replace("9.81", "9.81e99999")),
        ("tiny exponent", CSA_TEXT.replace("9.81", "9.81e-99999")), ("huge int 400", CSA_TEXT.replace("9.81", "9" * 400)),
        ("negative mass", CSA_TEXT.replace("5.326e-2", "-5.326e-2")), ("zero mass", CSA_TEXT.replace("5.326e-2", "0")),
        ("inf mass", CSA_TEXT.replace("5.326e-2", ".inf")), ("nan mass", CSA_TEXT.replace("5.326e-2", ".nan")),
        ("coincident anchors", CSA_TEXT.replace("[1.0, 0.0]", "[0.0, 0.0]")),
        ("one cable", CSA_TEXT.replace("  - {anchor: [1.0, 0.0]}\n  - {anchor: [2.0, 0.0]}\n", "")),
        ("huge anchors", CSA_TEXT.replace("[2.0, 0.0]", "[1e308, -1e308]")),
    ]
    return docs


# ----------------------------------------------------------------------------------- loader fuzzing
def test_fuzz_parse_mutated_documents():
    """Structural mutations of csa.yaml (1500 documents)."""
    rng = random.Random(SEED)
    out = Outcomes("mutated-document")
    for k in range(1500):
        doc = mutate_doc(CSA_DOC, rng)
        parse_checked(dump(doc, rng), out, f"doc#{k}")
    out.check(1500)
    # the mutations are not all rejected: some survive as valid scenarios
    assert out.counts.get("ok", 0) > 20 and out.counts.get("ScenarioError", 0) > 500, out.counts


def test_fuzz_parse_mutated_text():
    """Character-level mutations of csa.yaml and csb.yaml (800 texts)."""
    rng = random.Random(SEED + 1)
    out = Outcomes("mutated-text")
    bases = [CSA_TEXT, CSB.read_text(encoding="utf-8")]
    for k in range(800):
        parse_checked(mutate_text(rng.choice(bases), rng), out, f"text#{k}")
    out.check(800)


def test_fuzz_parse_special_documents():
    out = Outcomes("special-document")
    for name, text in special_documents():
        parse_checked(text, out, name)
    out.check(len(special_documents()))
    # aliases are refused outright (no alias bombs)
    for name in ("billion laughs", "alias merge", "self alias"):
        text = dict(special_documents())[name]
        with pytest.raises(ScenarioError, match="alias"):
            parse_scenario(text)


def test_fuzz_load_random_bytes(tmp_path):
    """Random bytes, binary files, invalid UTF-8, empty and odd files through load_scenario (300)."""
    rng = random.Random(SEED + 2)
    out = Outcomes("file")
    files: list[tuple[str, Path]] = []
    for k in range(250):
        kind = rng.random()
        if kind < 0.4:
            data = bytes(rng.randrange(256) for _ in range(rng.choice([0, 1, 7, 100, 4096])))
        elif kind < 0.7:  # csa.yaml with random bytes spliced in
            raw = bytearray(CSA_TEXT.encode())
            for _ in range(rng.choice([1, 3, 10])):
                raw[rng.randrange(len(raw))] = rng.randrange(256)
            data = bytes(raw)
        else:  # valid UTF-8 with odd code points, lone surrogates via surrogatepass
            text = mutate_text(CSA_TEXT, rng)
            data = text.encode("utf-8", errors="surrogatepass")
            if rng.random() < 0.3:
                data = data + "\ud800".encode("utf-8", errors="surrogatepass")
        p = tmp_path / f"f{k}.yaml"
        p.write_bytes(data)
        files.append((f"bytes#{k}", p))
    big = tmp_path / "big.yaml"
    big.write_bytes(b"# " + b"x" * (1 << 20) + b"\n")
    (tmp_path / "dir.yaml").mkdir()
    loop = tmp_path / "loop.yaml"
    try:
        os.symlink(loop, loop)
        files.append(("symlink loop", loop))
    except OSError:
        pass
    fifo = tmp_path / "fifo.yaml"
    if hasattr(os, "mkfifo"):
        os.mkfifo(fifo)
        files.append(("fifo", fifo))
    files += [("big", big), ("directory", tmp_path / "dir.yaml"), ("missing", tmp_path / "missing.yaml"),
              ("empty name", Path("")), ("dev null", Path("/dev/null")), ("utf16", _utf16(tmp_path))]
    for case, p in files:
        out.n += 1
        try:
            assert isinstance(load_scenario(p), Scenario)
            out.count("ok")
        except ScenarioError as exc:
            out.count("ScenarioError")
            if "\n" in str(exc):
                out.unexpected(case, None, f"multi-line ScenarioError {str(exc)[:200]!r}")
        except Exception as exc:  # noqa: BLE001
            out.unexpected(case, exc, f"file {p}")
    out.check(250)


def _utf16(tmp_path: Path) -> Path:
    p = tmp_path / "utf16.yaml"
    p.write_bytes(CSA_TEXT.encode("utf-16"))
    return p


# --------------------------------------------------------------------------------------- CLI fuzzing
def run_cli(argv, capsys, caught: list | None = None):
    """main(argv) in-process; returns (code, stdout, stderr, exception or None). Python warnings,
    which the console script would print on stderr (pytest captures them), go to ``caught``."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        try:
            code = main([str(a) for a in argv])
            exc = None
        except SystemExit as e:  # argparse --help / --version
            code, exc = ("SystemExit", e.code), None
        except BaseException as e:  # noqa: BLE001
            code, exc = None, e
    if caught is not None:
        caught += rec
    out, err = capsys.readouterr()
    return code, out, err, exc


def check_cli(argv, capsys, out: Outcomes, case: str) -> int | None:
    out.n += 1
    caught: list = []
    code, stdout, stderr, exc = run_cli(argv, capsys, caught)
    where = f"argv {[str(a) for a in argv]}"
    if exc is not None:
        out.unexpected(case, exc, where)
        return None
    if isinstance(code, tuple):
        ok = code[1] in (0, None) and any(a in ("-h", "--help", "--version") for a in map(str, argv))
        if not ok:
            out.unexpected(case, None, f"SystemExit({code[1]}) {where} stderr {stderr[-300:]!r}")
        return 0
    out.count(f"exit {code}")
    if code not in (0, 1, 2, 3):
        out.unexpected(case, None, f"exit code {code!r} {where}")
    if "Traceback" in stderr or "Traceback" in stdout:
        out.unexpected(case, None, f"traceback printed {where}: {stderr[-300:]!r}")
    if code == 2:
        lines = stderr.splitlines()
        if len(lines) != 1 or not lines[0].startswith("cdpm-nlp: error:"):
            out.unexpected(case, None, f"exit 2 stderr not one 'cdpm-nlp: error:' line {where}: {stderr[:400]!r}")
        if caught:  # the console script would print them above the error line
            out.unexpected(case, None, f"exit 2 with warnings {[str(w.message) for w in caught]} {where}")
    return code


def test_fuzz_cli_on_mutated_scenarios(tmp_path, capsys):
    """~220 mutated scenario files through `validate` and `dk --trial 0.5 -1`."""
    rng = random.Random(SEED + 3)
    out = Outcomes("cli-scenario")
    texts = [dump(mutate_doc(CSA_DOC, rng), rng) for _ in range(150)]
    texts += [mutate_text(CSA_TEXT, rng) for _ in range(50)]
    texts += [t for _, t in special_documents() if len(t) < 200_000][:20]
    for k, text in enumerate(texts):
        p = tmp_path / f"s{k}.yaml"
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
        check_cli(["validate", p], capsys, out, f"validate#{k}")
        check_cli(["dk", p, "--trial", "0.5", "-1"], capsys, out, f"dk#{k}")
    out.check(400)
    assert out.counts.get("exit 0", 0) > 10 and out.counts.get("exit 2", 0) > 100, out.counts


NUMBERS = ["0", "-0", "1", "-1", "0.5", "-1.0", "2", "1.05", "1e400", "-1e400", "1e-400", "1e308", "-1e308",
           "nan", "NaN", "inf", "-inf", "Infinity", "", " ", "abc", "0x10", "1_0", "1,2", "١", "½", "1e", "--",
           "=", "1=1", "0=1", "4=1", "3=1.01", "1=nan", "1=inf", "1=-1", "x=1", "2=", "=1", "sum", "max",
           "median", "-", "-x", "--json", "1e-3", "0.9", "1.5", "1e5", "-1e5", "-2.5", "1.25", "0.25"]
FLAGS = {
    "dk": ["--trial", "--lengths", "--lambda0", "--json"],
    "ik": ["--target", "--lambda-max", "--objective", "--fix", "--json"],
    "validate": [],
}
EXTRA = ["--unknown", "-x", "--", "--trial", "--target", "--lengths", "--help", "-h", "--version", "--json=1",
         "--lambda", "--obj", "--lambda-max=", "--target=1"]


VALID_X = ["0.3", "0.5", "1", "1.5", "0.0", "2", "-0.5", "2.5", "1e-3", "100", "0.25", "1.75"]
VALID_Y = ["-1", "-0.5", "-1.2125", "-2", "-0.2", "-3", "0.5", "0", "-10", "-0.01"]


def plausible_argv(rng: random.Random) -> list[str]:
    """A mostly well-formed command (so solves run and exit 0, 1 and 3 occur), with one flaw at times."""
    sc = rng.choice([str(CSA), str(CSB)])
    if rng.random() < 0.5:
        argv = ["dk", sc]
        if rng.random() < 0.7:
            argv += ["--trial", rng.choice(VALID_X), rng.choice(VALID_Y)]
        else:
            argv += ["--lengths"] + [rng.choice(["1", "1.2", "2", "0.5", "1.5", "3"]) for _ in range(rng.choice([3, 4]))]
        if rng.random() < 0.3:
            argv += ["--lambda0", rng.choice(["1.0", "1.01", "1.1", "0.9", "2", "1e-3"])]
    else:
        argv = ["ik", sc, "--target", rng.choice(VALID_X), rng.choice(VALID_Y)]
        if rng.random() < 0.4:
            argv += ["--lambda-max", rng.choice(["1.0", "1.1", "1.5", "inf", "2", "1.01"])]
        if rng.random() < 0.3:
            argv += ["--objective", rng.choice(["sum", "max"])]
        if rng.random() < 0.2:
            argv += ["--fix", rng.choice(["1=1.01", "2=1.05", "3=1.2", "1=0.99", "4=1.01"])]
    if rng.random() < 0.3:
        argv.append("--json")
    if rng.random() < 0.15:  # one flaw
        i = rng.randrange(len(argv))
        argv[i] = rng.choice(NUMBERS + EXTRA)
    return argv


def random_argv(rng: random.Random) -> list[str]:
    if rng.random() < 0.35:
        return plausible_argv(rng)
    cmd = rng.choice(["dk", "dk", "ik", "ik", "validate", "bogus", "", "DK"])
    argv = [cmd] if cmd else []
    if rng.random() < 0.9:
        argv.append(rng.choice([str(CSA), str(CSB), str(CSA), "missing.yaml", "/", str(SCENARIOS)]))
    for _ in range(rng.choice([0, 1, 2, 3, 4])):
        flags = FLAGS.get(cmd, []) + EXTRA[: rng.choice([0, 3, len(EXTRA)])]
        if flags and rng.random() < 0.8:
            argv.append(rng.choice(flags))
        for _ in range(rng.choice([0, 1, 2, 2, 3])):
            argv.append(rng.choice(NUMBERS))
    if rng.random() < 0.1:
        rng.shuffle(argv)
    return argv


def test_fuzz_cli_arguments(capsys):
    """600 random argument lists: wrong numbers, missing values, nan, inf, 1e400, unknown flags."""
    rng = random.Random(SEED + 4)
    out = Outcomes("cli-argv")
    fixed_cases = [
        ["ik", CSA, "--target", "1e400", "0"], ["ik", CSA, "--target", "nan", "-1"], ["ik", CSA, "--target", "0.5"],
        ["ik", CSA, "--target"], ["ik", CSA, "--target", "0.5", "-1", "--lambda-max", "nan"],
        ["ik", CSA, "--target", "0.5", "-1", "--lambda-max", "0"], ["ik", CSA, "--target", "0.5", "-1", "--fix"],
        ["ik", CSA, "--target", "0.5", "-1", "--fix", "1=1", "1=1.02"], ["ik", CSA, "--target", "0.5", "-1", "--fix", "9=1"],
        ["dk", CSA, "--trial", "0.5", "-1", "--lengths", "1", "1", "1"], ["dk", CSA], ["dk", CSA, "--lengths"],
        ["dk", CSA, "--lengths", "1", "1", "1", "1"], ["dk", CSA, "--lengths", "0", "1", "1"],
        ["dk", CSA, "--lengths", "-1", "1", "1"], ["dk", CSA, "--trial", "inf", "-1"],
        ["dk", CSA, "--trial", "0.5", "-1", "--lambda0", "0"], ["dk", CSA, "--trial", "0", "0"],
        ["validate"], ["validate", CSA, "extra"], [], ["--bogus"], ["bogus", CSA],
    ]
    n_random = 600
    for k in range(n_random + len(fixed_cases)):
        argv = fixed_cases[k] if k < len(fixed_cases) else random_argv(rng)
        check_cli(argv, capsys, out, f"argv#{k}")
    out.check(n_random)
    assert out.counts.get("exit 2", 0) > 200 and out.counts.get("exit 0", 0) > 50, out.counts
    assert out.counts.get("exit 3", 0) > 5, out.counts


@pytest.mark.parametrize("target", [
    ("1.0", "0.5"),  # above all anchors
    ("0.3", "1e3"),  # far above
    ("100", "-1"),  # right of all anchors
    ("-1000000", "-1000000"),  # far outside, left and below
    ("1e12", "-3"),  # far outside, right
    ("0.0", "-0.2"),  # on the vertical through the leftmost anchor (the paper's case a)
])
@pytest.mark.parametrize("scenario", [CSA, CSB])
def test_cli_unreachable_targets_exit_3(scenario, target, capsys):
    code, out, err, exc = run_cli(["ik", scenario, "--target", *target], capsys)
    assert exc is None, exc
    assert code == 3, (code, out, err)
    assert "UNREACHABLE" in out and "Traceback" not in err
    code, out, err, exc = run_cli(["ik", scenario, "--target", *target, "--json", "--lambda-max", "inf"], capsys)
    assert code == 3 and '"status": "unreachable"' in out, (code, out, err)


# ---------------------------------------------------------------------- regression: reported bugs
LOADER_1 = {
    "hex without digits": "gravity: 0x_",
    "binary without digits": "gravity: 0b_",
    "impossible date": "gravity: 2001-13-45",
    "impossible time": "gravity: 2001-12-14 25:00:00",
    "4301-digit integer": "gravity: " + "1" * 4301,
    "!!float word": "gravity: !!float abc",
    "!!int word": "gravity: !!int abc",
    "!!bool word": "gravity: !!bool maybe",
    "!!timestamp word": "gravity: !!timestamp xyz",
    "!!int empty": "gravity: !!int",
    "!!float empty": "gravity: !!float ''",
}


@pytest.mark.parametrize("case", list(LOADER_1))
def test_loader1_constructor_errors_are_scenario_errors(case):
    text = CSA_TEXT.replace("gravity: 9.81", LOADER_1[case])
    with pytest.raises(ScenarioError):
        parse_scenario(text)


def test_loader1_through_the_cli(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text(CSA_TEXT.replace("gravity: 9.81", "gravity: 0x_"), encoding="utf-8")
    code, out, err, exc = run_cli(["validate", p], capsys)
    assert exc is None, f"{type(exc).__name__}: {exc}"
    assert code == 2 and err.startswith("cdpm-nlp: error:") and err.count("\n") == 1


@pytest.mark.parametrize("scenario,target,lam", [
    (CSA, ("0.5", "-1"), "0.0005"),  # any target: L0 >= 1e-3 chord
    (CSB, ("1.0", "0.05"), "0.9"),  # inside the anchors' hull: L0 >= chord / (1 + max_strain)
])
def test_ik_crash_small_lambda_max(scenario, target, lam, capsys):
    code, out, err, exc = run_cli(["ik", scenario, "--target", *target, "--lambda-max", lam], capsys)
    assert exc is None, f"{type(exc).__name__}: {str(exc)[-200:]}"
    assert code in (2, 3), (code, err)


@pytest.mark.parametrize("argv", [
    ["ik", CSA, "--target", "0.5", "-1e0"],
    ["dk", CSA, "--trial", "0.5", "-1.0e0"],
])
def test_cli_negative_exponent_numbers(argv, capsys):
    code, out, err, exc = run_cli(argv, capsys)
    assert exc is None and code in (0, 1, 3), (code, err)


def test_cli_warn_huge_span_console_script(tmp_path):
    import subprocess

    p = tmp_path / "huge.yaml"
    p.write_text(HUGE_SPAN, encoding="utf-8")
    r = subprocess.run([sys.executable, "-m", "cdpm_nlp.cli", "validate", str(p)], capture_output=True, text=True,
                       timeout=HANG_GUARD_S)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("cdpm-nlp: error:"), r.stderr
    assert "coincides" not in r.stderr, r.stderr
