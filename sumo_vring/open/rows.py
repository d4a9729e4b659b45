"""The open run's recorded rows (trajectories.csv's columns): numbers as float arrays, texts as integer codes into
a table of their distinct values, kept so while the run records and decoded only when a text column is read.

The loop records each step's texts as codes (a vehicle's id and vType coded once at its departure, its role by
its type index, lanes and edges by a look-up per row), so the export writes the codes straight away instead of
building a Python string per row and step and finding the distinct ones again."""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

import numpy as np

NUMBERS = ("time", "position", "speed", "accel_cmd", "accel", "headway", "energy")
TEXTS = ("id", "role", "mode", "lane", "edge", "vtype")
#: the columns in the order the loop records them (trajectories.csv's order is OPEN_COLUMNS, open/export.py)
ORDER = ("time", "id", "role", "position", "speed", "accel_cmd", "accel", "headway", "energy", "mode", "lane",
         "edge", "vtype")


class Codes(dict):
    """text -> its code, the next free one for a text not seen yet (in the order first seen): ``table`` lists the
    texts by code."""

    def __init__(self, first: Iterable[str] = ()):
        super().__init__()
        self.table: list[str] = []
        for x in first:
            self[x]

    def __missing__(self, text: str) -> int:
        code = self[text] = len(self.table)
        self.table.append(text)
        return code

    def of(self, texts: list[str]) -> np.ndarray:
        """The codes of ``texts`` (int64)."""
        return np.fromiter(map(self.__getitem__, texts), np.int64, len(texts))


class Rows(Mapping):
    """Read-only columns: ``rows[name]`` is a float array (NUMBERS) or an object array of str (TEXTS, decoded
    from the codes on first read and kept); :meth:`coded` gives a text column's (table, codes) as recorded."""

    def __init__(self, numbers: dict[str, np.ndarray], texts: dict[str, tuple[list[str], np.ndarray]]):
        self._numbers, self._texts = numbers, texts
        self._decoded: dict[str, np.ndarray] = {}
        self._keys = [k for k in ORDER if k in numbers or k in texts]

    @classmethod
    def of(cls, columns: Mapping[str, np.ndarray]) -> Rows:
        """Rows of plain columns (texts as arrays of str): each text column's distinct values, in the order they
        first appear, and every row's code (one dict look-up a value)."""
        if isinstance(columns, Rows):
            return columns
        texts = {}
        for k in TEXTS:
            if k in columns:
                codes = Codes()
                values = np.asarray(columns[k], dtype=object).tolist()
                texts[k] = (codes.table, codes.of([str(x) for x in values]))
        return cls({k: np.asarray(columns[k], dtype=float) for k in NUMBERS if k in columns}, texts)

    def coded(self, name: str) -> tuple[list[str], np.ndarray]:
        """(table, codes) of a text column: its row i is ``table[codes[i]]``."""
        return self._texts[name]

    def __getitem__(self, name: str) -> np.ndarray:
        if name in self._numbers:
            return self._numbers[name]
        got = self._decoded.get(name)
        if got is None:
            table, codes = self._texts[name]
            lookup = np.empty(len(table), dtype=object)
            lookup[:] = table
            got = self._decoded[name] = lookup[codes]
        return got

    def __iter__(self) -> Iterator[str]:
        return iter(self._keys)

    def __len__(self) -> int:
        return len(self._keys)


class RowRecorder:
    """Collects the loop's rows a step at a time: numbers as arrays, texts as codes (:class:`Codes`), and makes
    the :class:`Rows` at the end. ``roles``: the role of each type index (the last one, index -1: "")."""

    def __init__(self, roles: list[str], edge_of: Mapping[str, str]):
        self.parts: dict[str, list[np.ndarray]] = {k: [] for k in ORDER}
        self.ids, self.vtypes, self.modes = Codes(), Codes(), Codes()
        self.lanes, self.edges = Codes(), Codes()
        self.roles = list(roles)
        self._edge_of = edge_of
        self._lane_edge = np.zeros(0, dtype=np.int64)   # lane code -> edge code

    def edge_codes(self, lane_codes: np.ndarray) -> np.ndarray:
        """The edge code of each lane code (each lane's edge asked of ``edge_of`` once)."""
        if len(self.lanes.table) > self._lane_edge.size:
            new = self.lanes.table[self._lane_edge.size:]
            more = self.edges.of([self._edge_of[x] for x in new])
            self._lane_edge = np.concatenate([self._lane_edge, more])
        return self._lane_edge[lane_codes]

    def add(self, **columns: np.ndarray) -> None:
        """One step's columns (every name of ORDER; texts as codes: role as type indices, -1 for none)."""
        for k, x in columns.items():
            self.parts[k].append(x)

    def rows(self) -> Rows:
        cat = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in self.parts.items()}
        role = cat["role"].astype(np.int64) % (len(self.roles))   # -1 (no type): the last entry, ""
        tables = {"id": self.ids.table, "role": self.roles, "mode": self.modes.table, "lane": self.lanes.table,
                  "edge": self.edges.table, "vtype": self.vtypes.table}
        return Rows({k: cat[k] for k in NUMBERS},
                    {k: (tables[k], role if k == "role" else cat[k].astype(np.int64)) for k in TEXTS})
