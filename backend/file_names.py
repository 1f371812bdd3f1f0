"""Client-supplied file names, normalized before they are parsed or stored (decisions #610-#612).

- A NUL anywhere in the name is refused with 400: no file system allows one, so the name is
  damaged or crafted, and PostgreSQL cannot store it in a text column at all while SQLite would.
- Every other control character (C0, DEL, C1: Unicode category Cc) and the Unicode line and
  paragraph separators are removed: they cannot be typed in a name, and they break the lines of
  logs, headers and the dashboard's tables. What is left keeps every ordinary Unicode character.
- Surrounding blanks are removed; a name left empty is refused with 422, as a missing one is.
"""

from __future__ import annotations

import unicodedata

from backend.errors import ServiceError

# Not category Cc, yet a line break to everything that prints the name.
_LINE_SEPARATORS = frozenset("\u2028\u2029")
# The database column's length (site_files.filename is VARCHAR(255)).
MAX_FILENAME_CHARS = 255


def _removed(character: str) -> bool:
    return unicodedata.category(character) == "Cc" or character in _LINE_SEPARATORS


def normalized_filename(raw: str) -> tuple[str, bool]:
    """The name to parse and store, and whether anything was removed from it; refuses NUL (400) and empty (422)."""
    if "\x00" in raw:
        raise ServiceError(
            400,
            "the uploaded file's name contains a NUL character, which no file name may hold; "
            "rename the file and upload it again. Nothing was stored.",
            field="file",
        )
    cleaned = "".join(character for character in raw if not _removed(character)).strip()
    if not cleaned:
        raise ServiceError(422, "the uploaded file has no name; its extension tells its format", field="file")
    return cleaned[:MAX_FILENAME_CHARS], cleaned != raw
