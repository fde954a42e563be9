"""The dashboard's TypeScript declarations are generated from the station's own documents
(web/README.md, "Types"): the committed schema files must be what the app builds now, so a REST
change that was not followed by ``tools/web_types.py`` and ``npm run types`` fails here (and the
web tests check the declarations against these files)."""

from __future__ import annotations

import json

import pytest

from tools import web_types


@pytest.fixture(scope="module")
def documents():
    return web_types.documents()


def test_the_committed_schema_files_are_what_the_station_builds(documents):
    for path, text in documents.items():
        assert path.exists(), f"{path} is missing: run python tools/web_types.py"
        committed = path.read_text(encoding="utf-8")
        assert committed == text, (f"{path.relative_to(web_types.ROOT)} is not the station's document: run "
                                   "`python tools/web_types.py` and then `npm run types` in web/")


def test_the_openapi_file_is_the_apps_document(documents):
    spec = json.loads(documents[web_types.TYPES_DIR / "openapi.json"])
    assert spec["openapi"].startswith("3.")
    for path in ("/api/v1/gains/{axis}", "/api/v1/status", "/api/v1/tuning/jobs", "/api/v1/missions",
                 "/api/v1/recordings"):
        assert path in spec["paths"], path
    assert "GainsIn" in spec["components"]["schemas"]


def test_the_telemetry_file_is_the_recordings_telemetry_schema(documents):
    from gcs.recording.schemas import telemetry_schema
    from gcs.shared.telemetry import FIELDS

    doc = json.loads(documents[web_types.TYPES_DIR / "telemetry.json"])
    sample = doc["components"]["schemas"]["Telemetry"]
    assert sample == telemetry_schema()
    assert list(sample["properties"]) == list(FIELDS)
