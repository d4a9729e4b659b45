"""Keeping every file SUMO writes inside the run folder.

A user's configuration may ask SUMO for outputs (``<output>`` options such as ``tripinfo-output``, logs) and
its additional files may declare detectors or meandata with a ``file`` attribute (a timedEvent ``dest``, a
calibrator ``output``), and a vType or vehicle a device output (``<param key="device.ssm.file">``, in an
additional or a route file, or one they ``<include>``); SUMO would write them beside the user's files.
:func:`redirected_outputs` gives the command-line options that send each configured output to the run folder
under its own base name, and :func:`additional_copies` / :func:`route_copies` rewrite, into the run folder, a
copy of each file that writes something (the user's files are only read). Without a run folder
(benchmarks, studies) every such output goes to the null device.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from sumo_vring.scenario.sumo_files import SumoFiles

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


def input_args(files: SumoFiles, folder: Path | None) -> list[str]:
    """The command-line items naming what SUMO loads: ``-c`` the configuration (or ``-n``/``-r`` the network and
    routes), the route files' copies when some write a file (:func:`route_copies`; given after ``-c`` they
    replace the configuration's route-files), and ``-a`` every additional file (:func:`additional_copies`)."""
    routes = route_copies(files.routes, folder, files.routes_writing) if files.routes_writing else list(files.routes)
    out = ["-c", files.config] if files.config else ["-n", files.net, "-r", ",".join(routes)]
    if files.config and files.routes_writing:
        out += ["-r", ",".join(routes)]
    adds = additional_copies(files.additional, folder)
    return out + (["-a", ",".join(adds)] if adds else [])


def additional_copies(files: tuple[str, ...], folder: Path | None) -> list[str]:
    """The additional files to load: the user's file as it is, or a copy in ``folder`` (or the process cache)
    whose written files point into ``folder`` (or the null device): see :func:`_redirected_copy`."""
    return [_redirected_copy(file, folder, f"input-{i}-", additional=True) for i, file in enumerate(files)]


def route_copies(files: tuple[str, ...], folder: Path | None, writing: frozenset[str]) -> list[str]:
    """The route files to load: those in ``writing`` (a device output ``<param>`` or an ``<include>``: the
    scenario's ``SumoFiles.routes_writing``) as rewritten copies (:func:`_redirected_copy`), the others as
    they are (not parsed again)."""
    return [_redirected_copy(file, folder, f"routes-{i}-", additional=False) if file in writing else file
            for i, file in enumerate(files)]


def _writers(root: ET.Element, additional: bool) -> list[tuple[ET.Element, str]]:
    """(element, attribute) of each file SUMO would write: in an additional file the detectors' and meandata's
    ``file``, a timedEvent's ``dest``, a calibrator's ``output``; in any file a vType's or vehicle's device
    output ``<param key="device.ssm.file" value=...>`` (:data:`~sumo_vring.scenario.sumo_options.WRITTEN_STR`)."""
    from sumo_vring.scenario.sumo_options import WRITTEN_STR
    out = [(el, a) for el in root.iter() for a in WRITING_ATTRIBUTES
           if el.get(a) and not (a == "file" and el.tag == "include")] if additional else []
    return out + [(el, "value") for el in root.iter("param") if el.get("key") in WRITTEN_STR and el.get("value")]


def _redirected_copy(file: str, folder: Path | None, prefix: str, *, additional: bool,
                     chain: tuple[str, ...] = ()) -> str:
    """``file`` as it is when it writes nothing, else a copy named ``prefix`` + its name in ``folder`` (or the
    process cache) with each written file's path (:func:`_writers`) replaced by its base name (so SUMO writes
    it beside the copy, in ``folder``) or by the null device. Each ``<include href>`` is followed the same
    way (an included file that writes something becomes a copy too, named beside this copy; the others are
    named by their absolute paths in a copy)."""
    from sumo_vring.engines.roads import cache_dir

    tree = ET.parse(file)
    root = tree.getroot()
    includes = []
    for j, inc in enumerate(el for el in root.iter("include") if el.get("href")):
        target = str(Path(file).parent / inc.get("href"))   # an absolute href stays itself
        if target in chain + (file,):   # an include cycle: refused when the scenario was read
            continue
        got = _redirected_copy(target, folder, f"{prefix}{j}-", additional=additional, chain=chain + (file,))
        includes.append((inc, got, got != target))
    writers = _writers(root, additional)
    if not writers and not any(copied for _, _, copied in includes):
        return file
    for el, a in writers:
        el.set(a, os.devnull if folder is None else Path(el.get(a)).name)
    for inc, got, copied in includes:   # a copy sits beside this one; the user's file by its absolute path
        inc.set("href", Path(got).name if copied else str(Path(got).resolve()))
    copy = (folder if folder is not None else cache_dir()) / f"{prefix}{Path(file).name}"
    tree.write(copy, encoding="utf-8", xml_declaration=True)
    return str(copy)
