"""The docs stay true to the code (issue 12, section 5).

* docs/reproduction.md is what tools/make_reproduction.py writes from fresh runs today: regenerated into a
  temporary file and compared byte for byte (a stale page fails, with the diff).
* docs/equations.md lists every `\\label{eq:...}` of the paper, each with a function that imports (or
  "not implemented" and the reason); every dotted name on the page imports.
* docs/controllers.md has one line per registered law, and its roles, fallback and defaults are the
  code's.
* The README keeps the two quick-start commands, and every relative link in the docs points to a file.
"""

from __future__ import annotations

import difflib
import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAPER = Path(os.environ.get("VRING_PAPER", ROOT.parent / "shared" / "paper" / "virtual_rings_paper.tex"))
ROOTS = ("controllers.", "sumo_vring.")      #: dotted names under these packages must import
DOTTED = re.compile(r"`((?:controllers|sumo_vring)(?:\.[A-Za-z_][A-Za-z0-9_]*)+)`")


def _paper_labels() -> set[str]:
    if not PAPER.is_file():
        pytest.skip(f"the paper is not at {PAPER} (set VRING_PAPER)")
    return set(re.findall(r"\\label\{(eq:[^}]+)\}", PAPER.read_text(encoding="utf-8")))


def _resolve(dotted: str):
    """Import the longest importable module prefix of ``dotted``, then getattr the rest."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        module = ".".join(parts[:i])
        try:
            obj = importlib.import_module(module)
        except ModuleNotFoundError as exc:
            if exc.name and module.startswith(exc.name) and exc.name.startswith(parts[0]):
                continue              # this prefix is not a module: try a shorter one
            raise
        for attr in parts[i:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(dotted)


def _rows(text: str) -> list[list[str]]:
    """Cells of every markdown table row ('\\|' inside a cell is a literal bar)."""
    rows = []
    for line in text.splitlines():
        if line.startswith("|") and not re.match(r"^\|[-| ]+\|$", line):
            cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
            rows.append([c.strip() for c in cells])
    return rows


# ----------------------------------------------------------------------------------------------------------
# reproduction page
def test_reproduction_page_is_fresh(tmp_path):
    out = tmp_path / "reproduction.md"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "make_reproduction.py"), "--out", str(out)],
                          cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    committed = (DOCS / "reproduction.md").read_text(encoding="utf-8")
    fresh = out.read_text(encoding="utf-8")
    if fresh != committed:
        diff = "".join(list(difflib.unified_diff(committed.splitlines(True), fresh.splitlines(True),
                                                 "docs/reproduction.md (committed)", "fresh run"))[:80])
        pytest.fail("docs/reproduction.md is stale: regenerate it with `bash dev.sh python "
                    "tools/make_reproduction.py` and commit it, or fix what changed the numbers:\n" + diff)


# ----------------------------------------------------------------------------------------------------------
# equation index
def _index() -> dict[str, tuple[str, str]]:
    """label -> (function cell, notes cell) of docs/equations.md."""
    out = {}
    for cells in _rows((DOCS / "equations.md").read_text(encoding="utf-8")):
        m = re.fullmatch(r"`(eq:[^`]+)`", cells[0])
        if m:
            assert m.group(1) not in out, f"{m.group(1)} is listed twice in docs/equations.md"
            out[m.group(1)] = (cells[2], cells[3] if len(cells) > 3 else "")
    return out


def test_equation_index_lists_every_label_of_the_paper():
    labels, index = _paper_labels(), _index()
    missing, unknown = sorted(labels - index.keys()), sorted(index.keys() - labels)
    assert not missing, f"labels of the paper missing in docs/equations.md: {missing}"
    assert not unknown, f"docs/equations.md lists labels the paper does not have: {unknown}"


def test_equation_index_names_one_function_or_a_reason():
    bad = []
    for label, (function, notes) in _index().items():
        if function == "not implemented":
            if len(notes) < 20:
                bad.append(f"{label}: 'not implemented' needs the reason in the notes column")
        elif not DOTTED.fullmatch(function):
            bad.append(f"{label}: function cell {function!r} must be one `dotted.name` or 'not implemented'")
    assert not bad, "\n".join(bad)


def test_every_dotted_name_in_the_equation_index_imports():
    names = sorted(set(DOTTED.findall((DOCS / "equations.md").read_text(encoding="utf-8"))))
    assert len(names) > 30
    bad = []
    for name in names:
        try:
            _resolve(name)
        except (ImportError, AttributeError) as exc:
            bad.append(f"{name}: {type(exc).__name__}: {exc}")
    assert not bad, "docs/equations.md names functions that do not import (moved? update the page):\n" + "\n".join(bad)


# ----------------------------------------------------------------------------------------------------------
# the laws table
def _registry():
    """(name -> law class, name -> roles, name -> fallback) as the code declares them today.

    The one place this test knows where laws are registered: update it when the registry moves."""
    try:
        from controllers import registry
    except ImportError:     # before controllers/registry.py: the tables it replaces
        from controllers import LAWS
        from sumo_vring.model.connectivity import FALLBACK
        from sumo_vring.scenario import ROLE_LAWS
        roles = {name: {role for role, names in ROLE_LAWS.items() if name in names} for name in LAWS}
        return dict(LAWS), roles, dict(FALLBACK)
    table = registry.laws()
    return ({name: law.cls for name, law in table.items()}, {name: set(law.roles) for name, law in table.items()},
            {name: law.fallback for name, law in table.items() if law.fallback})


VALUE = r'"[^"]*"|\[[^\]]*\]|[-+0-9.eE]+'
PAIR = re.compile(rf"`([A-Za-z_][A-Za-z0-9_]*)` = ({VALUE})")


def _parse(text: str):
    text = text.strip()
    if text.startswith('"'):
        return text[1:-1]
    if text.startswith("["):
        return tuple(float(x) for x in text[1:-1].split(",") if x.strip())
    return float(text)


def _same(doc, code) -> bool:
    if isinstance(doc, str):
        return doc == code
    if isinstance(doc, tuple):
        return (isinstance(code, tuple) and len(doc) == len(code)
                and all(float(a) == float(b) for a, b in zip(doc, code)))
    return not isinstance(code, (str, tuple)) and float(code) == doc


def _law_rows() -> dict[str, list[str]]:
    text = (DOCS / "controllers.md").read_text(encoding="utf-8")
    section = text.split("## Laws", 1)[1].split("\n## ", 1)[0]
    return {cells[0].strip("`"): cells for cells in _rows(section) if cells[0].startswith("`")}


def test_law_table_has_one_line_per_registered_law():
    laws, _, _ = _registry()
    rows = _law_rows()
    assert sorted(rows) == sorted(laws), "docs/controllers.md: the laws table must have exactly one line per law " \
                                        f"(table: {sorted(rows)}, code: {sorted(laws)})"


def test_law_table_matches_the_code():
    laws, roles, fallback = _registry()
    from sumo_vring.scenario import preset_names
    presets = set(preset_names())
    bad = []
    for name, cells in _law_rows().items():
        if name not in laws:
            continue
        _, role_cell, equation, params, fall, preset_cell = cells[:6]
        law = laws[name]()
        if {r.strip() for r in role_cell.split(",")} != roles[name]:
            bad.append(f"{name}: roles {role_cell!r}, the code allows {sorted(roles[name])}")
        expected_fallback = f"`{fallback[name]}`" if name in fallback else "–"
        if fall != expected_fallback:
            bad.append(f"{name}: fallback {fall!r}, the code's is {expected_fallback!r}")
        if PAPER.is_file():
            for label in re.findall(r"\(([A-Za-z_]+)\)", equation):
                if f"eq:{label}" not in _paper_labels():
                    bad.append(f"{name}: equation ({label}) is not a label of the paper")
        for part in params.split(";"):
            part = part.strip()
            target = law
            if part.startswith("policy"):
                target = law.policy
                m = re.fullmatch(r"policy as `(\w+)`", part)
                if m:
                    if law.policy != laws[m.group(1)]().policy:
                        bad.append(f"{name}: policy differs from {m.group(1)}'s")
                    continue
            for key, value in PAIR.findall(part):
                if not hasattr(target, key):
                    bad.append(f"{name}: no parameter {key!r}")
                elif not _same(_parse(value), getattr(target, key)):
                    bad.append(f"{name}: {key} = {value} in the table, {getattr(target, key)!r} in the code")
        for preset in re.findall(r"`([^`]+)`", preset_cell):
            if preset not in presets and "=" not in preset:
                bad.append(f"{name}: preset {preset!r} does not exist")
    assert not bad, "docs/controllers.md disagrees with the code:\n" + "\n".join(bad)


def test_every_scenario_key_is_documented():
    """Every TOML key the loader accepts is named (in backticks) in docs/scenarios.md or docs/controllers.md."""
    import dataclasses

    from controllers import RangePolicy
    from sumo_vring import scenario
    from sumo_vring.model.composition import KEYS as COMPOSITION_KEYS
    from sumo_vring.model.connectivity import LinkSpec
    from sumo_vring.model.energy import EnergyModel

    laws, _, _ = _registry()
    fields = lambda cls: [f.name for f in dataclasses.fields(cls) if f.name not in ("policy", "size")]
    keys = {"top level": list(scenario.TOP_KEYS), "[network]": ["kind", "length", "file", "speed"],
            "[lead]": fields(scenario.LeadProfile), "[perturbation]": fields(scenario.Perturbation),
            "[energy]": fields(EnergyModel), "vehicle body": fields(scenario.Body),
            "vehicle entry": ["id", "role", "law", "count", "connected", "link", "replay"],
            "range policy": fields(RangePolicy), "[composition]": list(COMPOSITION_KEYS), "link": fields(LinkSpec)}
    keys.update({f"law {name}": fields(cls) for name, cls in laws.items()})
    text = (DOCS / "scenarios.md").read_text(encoding="utf-8") + (DOCS / "controllers.md").read_text(encoding="utf-8")
    documented = (set(re.findall(r"`([A-Za-z_][A-Za-z0-9_]*)`", text)) | set(re.findall(r"^([a-z_]+) =", text, re.M))
                  | set(re.findall(r"`\[\[?([a-z_]+)\]\]?`", text)))
    missing = [f"{where}: {key}" for where, names in keys.items() for key in names if key not in documented]
    assert not missing, "scenario keys missing in docs/scenarios.md / docs/controllers.md:\n" + "\n".join(missing)


# ----------------------------------------------------------------------------------------------------------
# README and links
def test_readme_keeps_the_two_quick_start_commands():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for command in ("bash dev.sh run ", "bash dev.sh test "):
        assert f"\n{command}" in readme, f"README.md lost the quick-start command {command.strip()!r}"
    assert "bash dev.sh test" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 130, "README.md should stay short: move details to docs/"


def test_relative_links_point_to_files():
    bad = []
    for page in [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" in target:
                continue
            if not (page.parent / target).exists():
                bad.append(f"{page.relative_to(ROOT)}: link to {target} does not exist")
    assert not bad, "\n".join(bad)
