"""``/api/v1/me``: what the key in the request may do, so a page shows only the controls it can use."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel


class CallerPublic(BaseModel):
    key_id: int
    role: Literal["admin", "site_manager", "fleet"]
    # False for a fleet key: no uploads, scenarios, jobs or plans.
    can_write: bool
    # The sites this key sees; null for an admin key, which sees every site.
    site_ids: list[int] | None
