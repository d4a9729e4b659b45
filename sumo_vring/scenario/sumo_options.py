"""SUMO's own option list, and ``[sumo] args`` checked against it before SUMO starts.

The list comes from the installed SUMO itself (``sumo --save-template stdout``: every option with its section,
type and synonyms), read once per process. From it:

* an option SUMO does not know (``--frobnicate``) is refused, as SUMO would refuse it, but before anything runs;
* an option the scenario owns (the step, the time window, the input files, see :data:`OWNED`) is refused with
  the key to use instead: SUMO quits on an option given twice;
* an option that makes SUMO write a file (:func:`writes_file`: every FILE-typed option of the ``output`` and
  ``report`` sections, every ``*-output`` / ``*.output`` option elsewhere, and the devices' output files
  typed STR, :data:`WRITTEN_STR`) is redirected into the run folder under its own base name, as the
  configuration's own outputs are (:mod:`sumo_vring.open.files`);
* an option that makes SUMO do something else than run (``--save-template``, ``--help``, ...) is refused.
"""

from __future__ import annotations

import functools
import os
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from sumo_vring.core.errors import ScenarioError

#: options the scenario file owns: SUMO option -> the key that sets it
OWNED = {"step-length": "step (the scenario's step)", "end": "duration", "begin": "the configuration's <begin>",
         "configuration-file": "sumo.config", "net-file": "sumo.net", "route-files": "sumo.routes",
         "additional-files": "sumo.additional", "remote-port": "nothing (libsumo runs SUMO in-process)",
         "start": "--gui", "quit-on-end": "--gui"}
#: options after which SUMO does not run the simulation
NOT_A_RUN = ("save-configuration", "save-template", "save-schema", "help", "version", "print-options",
             "save-commented")
#: options that move every output elsewhere (a path prefix or suffix)
MOVES_OUTPUTS = ("output-prefix", "output-suffix")
#: FILE-typed options of the output sections that SUMO reads
READ_FILES_SUFFIX = ("input-file",)
BOOL_WORDS = ("true", "false", "on", "off", "yes", "no", "1", "0", "t", "f")


@dataclass(frozen=True)
class Option:
    name: str          #: long name, without dashes
    section: str       #: the template's section (output, report, processing, ...)
    type: str          #: BOOL, FILE, FLOAT, INT, STR, TIME, STR[] ...


@functools.lru_cache(maxsize=1)
def sumo_options() -> tuple[dict[str, Option], dict[str, str]]:
    """Every option of the installed SUMO by long name, and every synonym -> its long name."""
    from sumo_vring.core.sumo_home import sumo_binary
    try:
        text = subprocess.run([sumo_binary(False), "--save-template", "stdout"], capture_output=True, text=True,
                              timeout=60, check=True).stdout
        root = ET.fromstring(text[text.index("<"):])
    except (OSError, subprocess.SubprocessError, ValueError, ET.ParseError) as exc:
        raise ScenarioError(f"sumo.args: cannot read SUMO's option list (sumo --save-template): {exc}") from None
    options: dict[str, Option] = {}
    synonyms: dict[str, str] = {}
    for section in root:
        for el in section:
            options[el.tag] = Option(el.tag, section.tag, el.get("type", ""))
            for syn in el.get("synonymes", "").split():
                synonyms[syn] = el.tag
    for name in ("help", "version", "print-options"):   # handled by SUMO's command line, not in the template
        options.setdefault(name, Option(name, "configuration", "BOOL"))
    return options, synonyms


#: options SUMO's template types STR that name a file SUMO writes (a device's output; also the vType and
#: vehicle ``<param>`` keys of the same name)
WRITTEN_STR = ("device.ssm.file", "device.toc.file")


def writes_file(opt: Option) -> bool:
    """Whether SUMO writes the file this option names (see the module docstring)."""
    if opt.name in WRITTEN_STR:
        return True
    if opt.type != "FILE" or opt.name.endswith(READ_FILES_SUFFIX):
        return False
    return (opt.section in ("output", "report") or opt.name.endswith(("-output", ".output"))
            or opt.name.startswith("save-"))


def lookup(token: str) -> Option | None:
    """The option a command-line token (``--name``, ``-n``, ``--name=value``) names; None if unknown."""
    options, synonyms = sumo_options()
    name = token.lstrip("-").split("=", 1)[0]
    name = synonyms.get(name, name)
    return options.get(name)


def parse_args(args: tuple[str, ...]) -> list[tuple[Option, str | None]]:
    """``[sumo] args`` as (option, value) pairs, checked (ScenarioError naming the option): known to SUMO, not
    owned by the scenario, not one that stops SUMO from running or moves every output."""
    out: list[tuple[Option, str | None]] = []
    i = 0
    while i < len(args):
        token = args[i]
        if not token.startswith("-") or token in ("-", "--"):
            raise ScenarioError(f"sumo.args: {token!r} is not a SUMO option (options start with --, each "
                                f"followed by its value)")
        opt = lookup(token)
        if opt is None:
            raise ScenarioError(f"sumo.args: {token.split('=', 1)[0]!r}: SUMO has no such option (sumo --help "
                                f"lists them)")
        if opt.name in OWNED:
            raise ScenarioError(f"sumo.args: --{opt.name} is set by the scenario: use {OWNED[opt.name]} instead")
        if opt.name in NOT_A_RUN:
            raise ScenarioError(f"sumo.args: --{opt.name} makes SUMO stop without running the simulation")
        if opt.name in MOVES_OUTPUTS:
            raise ScenarioError(f"sumo.args: --{opt.name} would move every output out of the run folder: "
                                f"name each output instead")
        if "=" in token:
            value: str | None = token.split("=", 1)[1]
            i += 1
        elif opt.type == "BOOL":
            nxt = args[i + 1] if i + 1 < len(args) else None
            value = nxt if nxt is not None and nxt.lower() in BOOL_WORDS else None
            i += 1 if value is None else 2
        else:
            if i + 1 >= len(args):
                raise ScenarioError(f"sumo.args: --{opt.name} needs a value ({opt.type})")
            value = args[i + 1]
            i += 2
        if any(o.name == opt.name for o, _ in out):
            raise ScenarioError(f"sumo.args: --{opt.name} is given twice (SUMO quits on that)")
        out.append((opt, value))
    return out


def given(args: tuple[str, ...]) -> set[str]:
    """The long names of the options ``args`` sets (args already checked by :func:`parse_args`)."""
    return {opt.name for opt, _ in parse_args(args)}


def redirected_args(args: tuple[str, ...], folder: Path | None) -> list[str]:
    """``args`` with the value of every option that writes a file replaced by ``<folder>/<base name>`` (the
    null device without a folder), each file SUMO reads made absolute (from the current directory: SUMO
    runs in the run folder, :func:`sumo_vring.open.loop.working_directory`); every other option as given."""
    out: list[str] = []
    for opt, value in parse_args(args):
        if value is not None and writes_file(opt):
            value = os.devnull if folder is None else str(folder / Path(value).name)
        elif value and opt.type == "FILE":
            value = ",".join(str(Path(v).absolute()) if v else v for v in value.split(","))
        out += [f"--{opt.name}"] + ([] if value is None else [value])
    return out
