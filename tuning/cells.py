"""Resumable sweep output: every finished cell is appended to ``DIR/cells.jsonl`` at once.

The first line names the sweep (its spec and controller); each further line is one episode,
``{"key": "f,d,p", "value": [ok, t_end]}`` (force, direction and phase indices). The other
long jobs keep their finished units the same way (:class:`ResultStore`). Rerunning the same
command with the same ``--out`` reuses the cells already there and simulates the rest; a
different sweep in the same folder is refused. A line torn by a kill is ignored.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

from nmpc.exceptions import ConfigError

FILE = "cells.jsonl"


def sweep_identity(spec, controller: str) -> dict:
    """What makes two sweeps the same: every field of the spec and the controller."""
    ident = {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(spec).items()}
    ident["env_kwargs"] = [list(kv) for kv in spec.env_kwargs]
    ident["controller"] = controller
    if ident.get("onset_by") == "clock":  # the default, as the stores written before the field name it
        del ident["onset_by"]
    return json.loads(json.dumps(ident))  # the form it takes once written


class CellStore:
    """The cells of one sweep in ``folder/cells.jsonl`` (see the module docstring): a
    :class:`ResultStore` keyed by ``"f,d,p"`` with ``[ok, t_end]`` values."""

    def __init__(self, folder: str | Path, spec, controller: str) -> None:
        self._store = ResultStore(Path(folder) / FILE, {"kind": "sweep", **sweep_identity(spec, controller)})
        self.path = self._store.path
        self.cells: dict[tuple[int, int, int], tuple[bool, float]] = {}
        for key, value in self._store.results.items():
            try:
                f, d, p = (int(v) for v in key.split(","))
                self.cells[(f, d, p)] = (bool(value[0]), float(value[1]))
            except (ValueError, TypeError, IndexError):
                continue
        self.reused = len(self.cells)

    def add(self, cell: tuple[int, int, int], ok: bool, t_end: float) -> None:
        self.cells[cell] = (bool(ok), float(t_end))
        self._store.add(",".join(str(int(v)) for v in cell), [bool(ok), float(t_end)])


class ResultStore:
    """Results by key in a JSON-lines file: a header naming the job, then one ``{"key", "value"}``
    per finished unit of work (a scan, a variant, a trial), appended and synced as it finishes.
    Reopening it with the same identity reuses the results; another identity is refused."""

    def __init__(self, path: str | Path, identity: dict) -> None:
        self.path = Path(path)
        self.identity = json.loads(json.dumps(identity))
        self.results: dict[str, object] = {}
        if self.path.exists():
            lines = self.path.read_text().splitlines()
            try:
                header = json.loads(lines[0])["job"]
            except (IndexError, KeyError, json.JSONDecodeError) as e:
                raise ConfigError(f"{self.path} is not a result file of this tool; use another --out") from e
            if header != self.identity:
                diff = [k for k in sorted(set(header) | set(self.identity)) if header.get(k) != self.identity.get(k)]
                what = ", ".join(f"{k}: {header.get(k)!r} there, {self.identity.get(k)!r} now" for k in diff)
                raise ConfigError(f"{self.path} holds another job ({what}); use another --out or delete it")
            for line in lines[1:]:
                try:
                    row = json.loads(line)
                    self.results[row["key"]] = row["value"]
                except (json.JSONDecodeError, KeyError, TypeError):
                    continue  # a line torn by a kill
            text = self.path.read_text()
            if not text.endswith("\n"):
                self.path.write_text(text[: text.rfind("\n") + 1])
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps({"job": self.identity}) + "\n")
        self.reused = len(self.results)

    def add(self, key: str, value) -> None:
        self.results[key] = value
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"key": key, "value": value}) + "\n")
            fh.flush()
            os.fsync(fh.fileno())
