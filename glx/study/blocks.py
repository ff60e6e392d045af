"""Generated blocks of the docs: the text between ``<!-- name:begin -->`` and
``<!-- name:end -->`` belongs to the script that writes it (named in the block)."""

from __future__ import annotations

from pathlib import Path


def replace_block(text: str, name: str, body: list[str]) -> str:
    """``text`` with the lines between the markers of block ``name`` replaced by ``body``
    (each marker kept on a line of its own); a ``ValueError`` where a marker is missing,
    so that a generator never writes nowhere."""
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if begin not in text or end not in text:
        raise ValueError(f"no block {name!r} ({begin} ... {end}) to replace")
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + "".join(line + "\n" for line in body) + end \
        + rest.split(end, 1)[1]


def write_block(path: Path, name: str, body: list[str]) -> None:
    """Replace block ``name`` of the file at ``path`` by ``body``."""
    path = Path(path)
    path.write_text(replace_block(path.read_text(), name, body))
