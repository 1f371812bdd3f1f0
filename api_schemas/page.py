"""The paging fields every list answer carries (``/sites``, ``/jobs``, ``/sites/{id}/files`` ...).

Lists page by keyset, as fleet APIs do (ISO 15143-3 links its fleet snapshot's pages with
``rel="next"``): ``limit`` items with ids above ``after_id``, in id order. A page that is not the
last names the next one in ``next`` and in a ``Link: <...>; rel="next"`` header (decision #507).
"""

from __future__ import annotations

from pydantic import BaseModel


class PageFields(BaseModel):
    # Items on this page (before paging, every item: a client that read it as the total reads ``total`` now).
    count: int
    # Items in the whole list, with the same filters.
    total: int
    # The next page's URL, relative to the service (the same as the Link header); null on the last page.
    next: str | None = None
