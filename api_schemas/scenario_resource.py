"""``/api/v1/sites/{id}/scenarios``: scenario documents, in the same JSON as the CLI's files."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel

from api_schemas.page import PageFields


class ScenarioPublic(BaseModel):
    id: int
    site_id: int
    name: str
    kind: str
    document: dict[str, Any]
    created_at: datetime


class ScenariosPublic(PageFields):
    data: list[ScenarioPublic]
