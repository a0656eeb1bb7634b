"""The mission store behind the REST CRUD: one JSON file per mission id in one directory."""

from __future__ import annotations

import json
import os
import re
import tempfile
import uuid
from pathlib import Path

from groundstation.core.mission.model import Mission, MissionError, parse_mission

_ID = re.compile(r"^[0-9a-f]{12}$")


class MissionStore:
    """Missions kept as JSON files in one directory, one per id, each exactly the mission file.

    Writes go to a temporary file and are renamed into place, so a crash never leaves half a
    mission; ids are never reused, so an import never overwrites anything."""

    def __init__(self, directory: str | os.PathLike) -> None:
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)

    def _path(self, mission_id: str) -> Path:
        if not _ID.match(mission_id):
            raise KeyError(mission_id)
        return self.dir / f"{mission_id}.json"

    def list(self) -> list[tuple[str, Mission | None, str]]:
        """(id, mission or None if the file no longer validates, error) for every stored file."""
        out: list[tuple[str, Mission | None, str]] = []
        for path in sorted(self.dir.glob("*.json")):
            if not _ID.match(path.stem):
                continue
            try:
                out.append((path.stem, parse_mission(path.read_bytes()), ""))
            except (MissionError, OSError) as exc:
                out.append((path.stem, None, str(exc)))
        return out

    def get(self, mission_id: str) -> Mission:
        path = self._path(mission_id)
        if not path.exists():
            raise KeyError(mission_id)
        return parse_mission(path.read_bytes())

    def create(self, mission: Mission) -> str:
        mission_id = uuid.uuid4().hex[:12]
        self._write(mission_id, mission)
        return mission_id

    def put(self, mission_id: str, mission: Mission) -> None:
        if not self._path(mission_id).exists():
            raise KeyError(mission_id)
        self._write(mission_id, mission)

    def delete(self, mission_id: str) -> None:
        path = self._path(mission_id)
        if not path.exists():
            raise KeyError(mission_id)
        path.unlink()

    def _write(self, mission_id: str, mission: Mission) -> None:
        fd, tmp = tempfile.mkstemp(dir=self.dir, prefix=".tmp-", suffix=".json")
        with os.fdopen(fd, "w") as f:
            json.dump(mission.model_dump(mode="json"), f, indent=2)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self._path(mission_id))
