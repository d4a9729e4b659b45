"""Keeping every file SUMO writes inside the run folder.

A user's configuration may ask SUMO for outputs (``<output>`` options such as ``tripinfo-output``, logs) and
its additional files may declare detectors or meandata with a ``file`` attribute; SUMO would write them beside
the user's files. :func:`redirected_outputs` gives the command-line options that send each configured output
to the run folder under its own base name, and :func:`additional_copies` rewrites, into the run folder, a
copy of each additional file that writes something (the user's files are only read). Without a run folder
(benchmarks, studies) every such output goes to the null device.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

#: configuration options (besides every ``*-output``) whose value is a file SUMO writes
WRITTEN = {"log", "message-log", "error-log", "netstate-dump", "full-output", "output-file"}


def _target(folder: Path | None, value: str) -> str:
    return os.devnull if folder is None else str(folder / Path(value).name)


def redirected_outputs(config: str, folder: Path | None) -> list[str]:
    """``--<option> <run folder>/<name>`` for every output file the configuration asks for."""
    root = ET.parse(config).getroot()
    out: list[str] = []
    for section in root:
        for el in section:
            tag, value = el.tag, el.get("value", "")
            if value and (tag.endswith("-output") or tag in WRITTEN):
                out += [f"--{tag}", _target(folder, value)]
    return out


def additional_copies(files: tuple[str, ...], folder: Path | None) -> list[str]:
    """The additional files to load: the user's file as it is, or a copy in ``folder`` (or the process cache)
    whose ``file`` attributes point into ``folder`` (or the null device)."""
    from sumo_vring.roads import cache_dir

    out = []
    for i, file in enumerate(files):
        tree = ET.parse(file)
        writers = [el for el in tree.getroot().iter() if el.get("file")]
        if not writers:
            out.append(file)
            continue
        for el in writers:
            el.set("file", os.devnull if folder is None else Path(el.get("file")).name)
        where = folder if folder is not None else cache_dir()
        copy = where / f"input-{i}-{Path(file).name}"
        tree.write(copy, encoding="utf-8", xml_declaration=True)
        out.append(str(copy))
    return out
