"""The README's generated blocks: the text between a pair of markers such as
``<!-- results:begin -->`` and ``<!-- results:end -->`` belongs to a benchmark script."""

from __future__ import annotations


def replace_block(text: str, begin: str, end: str, body: list[str]) -> str:
    """``text`` with the lines between the markers ``begin`` and ``end`` replaced by
    ``body`` (each marker kept on a line of its own); unchanged without both markers."""
    if begin not in text or end not in text:
        return text
    head, rest = text.split(begin, 1)
    return head + begin + "\n" + "".join(line + "\n" for line in body) + end \
        + rest.split(end, 1)[1]
