"""Gain presets saved by the pilots, beside the paper's built-in ones.

A tuning result or a hand-tuned set is worth keeping across restarts, so user presets live in a
JSON file in the user's data directory (``presets.json`` next to the default recordings folder;
``XDG_DATA_HOME`` moves it, as it does the recordings). Each preset holds one axis or both, as
``PUT /api/v1/gains/{axis}`` takes them, and is validated by :class:`AxisGains` when saved.
The file is rewritten whole through a temporary file, so a crash leaves the old or the new one.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

from gcs.control.gains import PRESETS, AxisGains
from sim.errors import RangeError

#: A preset's name: what a pilot types ("my first tune"), and still safe wherever it goes: a key
#: of presets.json, a URL path segment, a file name if a preset is ever exported. So no '/',
#: '\\' or control characters, no leading or trailing space or dot (no "..", no hidden file), and
#: single spaces only (no two names a pilot cannot tell apart on screen).
NAME = re.compile(r"(?!.*  )[A-Za-z0-9](?:[A-Za-z0-9 _.-]{0,38}[A-Za-z0-9])?")
NAME_RULE = ("1 to 40 characters: letters A-Z a-z, digits, single spaces, '_', '.', '-', "
             "starting and ending with a letter or digit")
MAX_PRESETS = 200


def default_path() -> Path:
    import platformdirs

    return platformdirs.user_data_path("l2rov-gcs") / "presets.json"


class UserPresets:
    def __init__(self, path: Path | None = None):
        self.path = Path(path) if path is not None else default_path()

    def all(self) -> dict[str, dict]:
        try:
            data = json.loads(self.path.read_text())
        except (FileNotFoundError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def get(self, name: str) -> dict | None:
        return self.all().get(name)

    def save(self, name: str, gains: dict[str, AxisGains]) -> dict[str, dict]:
        if not isinstance(name, str) or not NAME.fullmatch(name):
            raise RangeError("name", name, NAME_RULE, f"name = {name!r} is not a preset name: {NAME_RULE}")
        if name in PRESETS:
            raise RangeError("name", name, f"a name other than the built-in {', '.join(PRESETS)}",
                             f"name = {name!r} is a built-in preset; choose another name")
        data = self.all()
        if name not in data and len(data) >= MAX_PRESETS:
            raise RangeError("name", name, f"at most {MAX_PRESETS} presets",
                             f"already {MAX_PRESETS} presets: delete one")
        data[name] = {a: g.to_json() for a, g in gains.items()}
        self._write(data)
        return data

    def delete(self, name: str) -> bool:
        data = self.all()
        if name not in data:
            return False
        del data[name]
        self._write(data)
        return True

    def _write(self, data: dict) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(".tmp")
        tmp.write_text(json.dumps(data, indent=1, sort_keys=True))
        os.replace(tmp, self.path)
