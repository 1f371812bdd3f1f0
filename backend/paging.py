"""Keyset paging for the list routes: ``?limit=&after_id=``, a ``next`` URL and a ``Link: rel="next"`` header.

Keyset (ids above the last one seen) rather than offsets: a page does not shift when rows are
added while a client walks the list, and the database seeks by the primary key instead of
counting past skipped rows (decision #507).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from fastapi import Depends, Query, Request, Response
from sqlalchemy import Select, func, select
from sqlalchemy.orm import InstrumentedAttribute, Session

from backend.dependencies import MAX_ROW_ID
from backend.errors import COMMON_ERRORS
from backend.optional_fields import optional_query

# 50 a page: a dashboard screen of jobs or files; 500 at most keeps one answer under a few MB.
DEFAULT_PAGE_LIMIT = 50
MAX_PAGE_LIMIT = 500

# Every list route's documented answers: the errors, and the Link header on its 200 answer.
LIST_RESPONSES: dict[int | str, dict[str, Any]] = {
    **COMMON_ERRORS,
    200: {
        "description": "one page of the list, in id order",
        "headers": {
            "Link": {
                "description": 'the next page, `<url>; rel="next"` (RFC 8288), when this is not the last page',
                "schema": {"type": "string"},
            }
        },
    },
}


@dataclass(frozen=True)
class PageRequest:
    limit: int
    after_id: int | None
    request: Request
    response: Response


def page_request(
    request: Request,
    response: Response,
    limit: Annotated[
        int, Query(ge=1, le=MAX_PAGE_LIMIT, description=f"items per page (default {DEFAULT_PAGE_LIMIT})")
    ] = DEFAULT_PAGE_LIMIT,
    after_id: Annotated[
        int | None,
        optional_query(ge=0, le=MAX_ROW_ID, description="the last id of the previous page (its `next` link)"),
    ] = None,
) -> PageRequest:
    return PageRequest(limit, after_id, request, response)


PageDep = Annotated[PageRequest, Depends(page_request)]


@dataclass(frozen=True)
class Page:
    rows: list[Any]
    total: int
    next: str | None

    def fields(self, data: list[Any]) -> dict[str, Any]:
        """The list answer's fields: ``data`` (the rows as wire models), ``count``, ``total``, ``next``."""
        return {"data": data, "count": len(data), "total": self.total, "next": self.next}


def paged(session: Session, query: Select[Any], id_column: InstrumentedAttribute[int], page: PageRequest) -> Page:
    """One page of ``query``'s rows by ascending ``id_column``; sets the ``Link`` header when more follow."""
    total = session.scalar(select(func.count()).select_from(query.order_by(None).subquery())) or 0
    keyset = query.order_by(id_column)
    if page.after_id is not None:
        keyset = keyset.where(id_column > page.after_id)
    rows = list(session.scalars(keyset.limit(page.limit + 1)))
    next_url = None
    if len(rows) > page.limit:
        rows = rows[: page.limit]
        following = page.request.url.include_query_params(limit=page.limit, after_id=rows[-1].id)
        next_url = f"{following.path}?{following.query}"
        page.response.headers["Link"] = f'<{next_url}>; rel="next"'
    return Page(rows, total, next_url)
