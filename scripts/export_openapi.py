"""Write the service's OpenAPI document to a file, from ``create_app`` alone: no server, no database.

The dashboard's typed client (``frontend/src/api/schema.d.ts``) is generated from it by
``scripts/gen_api_client.sh``; CI regenerates it and fails on a difference.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from backend.app import create_app
from backend.settings import Settings


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python scripts/export_openapi.py OUT.json", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as data_dir:  # create_app makes its data folder; keep it out of the repo
        app = create_app(Settings(data_dir=Path(data_dir)))
        document = app.openapi()
    Path(argv[0]).write_text(json.dumps(document, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
