"""Keeping every file SUMO writes inside the run folder.

A user's configuration may ask SUMO for outputs (``<output>`` options such as ``tripinfo-output``, logs) and
its additional files may declare detectors or meandata with a ``file`` attribute (a timedEvent ``dest``, a
calibrator ``output``); SUMO would write them beside
the user's files. :func:`redirected_outputs` gives the command-line options that send each configured output
to the run folder under its own base name, and :func:`additional_copies` rewrites, into the run folder, a
copy of each additional file that writes something (the user's files are only read). Without a run folder
(benchmarks, studies) every such output goes to the null device.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

#: attributes of additional-file elements that name a file SUMO writes (detectors and meandata: file,
#: timedEvent: dest, calibrators: output)
WRITING_ATTRIBUTES = ("file", "dest", "output")


def _target(folder: Path | None, value: str) -> str:
    return os.devnull if folder is None else str(folder / Path(value).name)


def redirected_outputs(config: str, folder: Path | None) -> list[str]:
    """``--<option> <run folder>/<name>`` for every output file the configuration asks for (every option that
    writes a file by SUMO's own option list: :func:`sumo_vring.scenario.sumo_options.writes_file`)."""
    from sumo_vring.scenario.sumo_options import lookup, writes_file
    root = ET.parse(config).getroot()
    out: list[str] = []
    for section in root:
        for el in section:
            tag, value = el.tag, el.get("value", "")
            opt = lookup(tag)
            if value and opt is not None and writes_file(opt):
                out += [f"--{opt.name}", _target(folder, value)]
    return out


def additional_copies(files: tuple[str, ...], folder: Path | None) -> list[str]:
    """The additional files to load: the user's file as it is, or a copy in ``folder`` (or the process cache)
    whose ``file`` attributes point into ``folder`` (or the null device)."""
    from sumo_vring.engines.roads import cache_dir

    out = []
    for i, file in enumerate(files):
        tree = ET.parse(file)
        writers = [(el, a) for el in tree.getroot().iter() for a in WRITING_ATTRIBUTES
                   if el.get(a) and not (a == "file" and el.tag == "include")]
        if not writers:
            out.append(file)
            continue
        for el, a in writers:
            el.set(a, os.devnull if folder is None else Path(el.get(a)).name)
        where = folder if folder is not None else cache_dir()
        copy = where / f"input-{i}-{Path(file).name}"
        tree.write(copy, encoding="utf-8", xml_declaration=True)
        out.append(str(copy))
    return out
