"""Shared plumbing of the readers: streaming XML with line numbers, gzip detection, records to
``[T, N]`` arrays and to a log.

Readers never build a DOM: :func:`stream_xml` feeds the file to expat in fixed-size chunks and
calls the handlers per element, so memory is bounded by what the handlers keep.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Callable
from typing import Any
from xml.parsers import expat

import numpy as np

from .._stream import (  # noqa: F401  (the bounded reading layer, re-exported for the readers)
    GZIP_MAGIC,
    check_input_file,
    exists,
    file_kind,
    file_size,
    is_folder,
    open_maybe_gzip,
    parse_json,
    read_all,
    read_bounded,
    read_line,
    read_parquet_table,
    text_stream,
)
from ..driving_log import DrivingLog
from ..errors import LogFormatError, where
from ..limits import DEFAULT_LIMITS, Limits, check_limits

CHUNK_BYTES = 1 << 20
"""Bytes handed to expat per call [B]."""

LOG_UNITS = "x, y [m] box centre; heading [rad, CCW from +x]; speed [m/s]; dt [s]"
"""``metadata["units"]`` of the logs the readers make."""

StartHandler = Callable[[str, dict[str, str], int], None]
EndHandler = Callable[[str, int], None]


def stream_xml(
    path: str | os.PathLike[str],
    start: StartHandler,
    end: EndHandler | None = None,
    *,
    what: str,
    on_chunk: Callable[[int], None] | None = None,
    text: Callable[[str], None] | None = None,
    limits: Limits = DEFAULT_LIMITS,
) -> int:
    """Parse ``path`` (plain or gzipped XML) with expat, calling ``start(name, attrs, line)`` and
    ``end(name, line)`` per element, and ``text(data)`` with character data when given (expat
    may split one element's text over several calls). Returns the number of lines read.

    Malformed or truncated XML and unreadable gzip data raise :class:`LogFormatError` naming the
    file and line; ``what`` names the expected content in the fix (e.g. ``"SUMO FCD output"``).
    ``on_chunk(offset)`` is called after every chunk with the bytes consumed from the file on
    disk so far (compressed bytes for gzip), for progress bars.

    Bounded while streaming: elements nested deeper than ``limits.max_xml_depth`` (expat keeps
    every open element) and a tag or text run longer than ``limits.max_line_length`` bytes
    (expat re-scans an unfinished token with every chunk: one endless attribute would take
    minutes and gigabytes) are refused.
    """
    name = str(path)
    check_limits(limits, f"reading {name}")
    parser = expat.ParserCreate()
    parser.buffer_text = False
    depth = 0

    def on_start(tag: str, attrs: dict[str, str]) -> None:
        nonlocal depth
        depth += 1
        if depth > limits.max_xml_depth:
            raise LogFormatError(
                f"{where(name, tag, parser.CurrentLineNumber)}elements nested more than "
                f"Limits.max_xml_depth={limits.max_xml_depth} deep; expected {what}, whose "
                "elements nest a few levels"
            )
        start(tag, attrs, parser.CurrentLineNumber)

    def on_end(tag: str) -> None:
        nonlocal depth
        depth -= 1
        if end is not None:
            end(tag, parser.CurrentLineNumber)

    parser.StartElementHandler = on_start
    parser.EndElementHandler = on_end
    if text is not None:
        parser.buffer_text = True
        parser.CharacterDataHandler = text
    since_tag = 0  # bytes since the last '<'

    handle = open_maybe_gzip(path, limits=limits, what=what)
    at_end = False
    with handle:
        try:
            while True:
                try:
                    chunk = handle.read(CHUNK_BYTES)
                except (EOFError, OSError, zlib.error) as exc:
                    raise LogFormatError(
                        f"{where(name, line=parser.CurrentLineNumber)}the gzip stream is truncated "
                        f"or corrupt ({exc}); re-write the file (gzip it again after the "
                        f"simulation finished)"
                    ) from None
                at_end = not chunk
                since_tag = check_token_length(
                    chunk, since_tag, name, limits, parser.CurrentLineNumber, what
                )
                parser.Parse(chunk, at_end)
                if on_chunk is not None:
                    raw = getattr(handle, "fileobj", handle)  # compressed offset for gzip
                    on_chunk(raw.tell())
                if not chunk:
                    break
        except expat.ExpatError as exc:
            reason = expat.errors.messages.get(exc.code, str(exc))
            if at_end or reason == expat.errors.XML_ERROR_NO_ELEMENTS:
                fix = (
                    f"the file ends before its root element is closed: it is truncated or "
                    f"empty. Re-run the producer to the end, or close the open elements to keep "
                    f"what is there; expected {what}"
                )
            else:
                fix = f"the XML is malformed; expected {what}"
            raise LogFormatError(
                f"{where(name, line=exc.lineno)}{reason} (column {exc.offset}); {fix}"
            ) from None
        except (LookupError, UnicodeError) as exc:  # e.g. encoding="abc" in the XML declaration
            raise LogFormatError(
                f"{where(name, line=parser.CurrentLineNumber)}cannot decode the file ({exc}); "
                "declare a real encoding (SUMO writes UTF-8) or remove the encoding attribute"
            ) from None
    return int(parser.CurrentLineNumber)


def check_token_length(
    chunk: bytes, since_tag: int, name: str, limits: Limits, line: int | None, what: str
) -> int:
    """Bytes since the last ``<`` once ``chunk`` is read; :class:`LogFormatError` when a run
    without ``<`` (one tag with its attributes, or one text) exceeds ``limits.max_line_length``."""
    marks = np.flatnonzero(np.frombuffer(chunk, np.uint8) == 60)  # b"<"
    if marks.size == 0:
        longest, since_tag = since_tag + len(chunk), since_tag + len(chunk)
    else:
        gaps = np.diff(marks)
        longest = max(since_tag + int(marks[0]), int(gaps.max()) if gaps.size else 0)
        since_tag = len(chunk) - int(marks[-1])
    if longest > limits.max_line_length:
        raise LogFormatError(
            f"{where(name, line=line)}a tag or text of more than "
            f"Limits.max_line_length={limits.max_line_length} bytes; expected {what} (a cut, "
            "corrupt or hostile file; raise the limit if it is real)"
        )
    return since_tag


def parse_float(
    attrs: dict[str, str],
    key: str,
    *,
    source: str,
    line: int,
    element: str,
    limit: float,
    fix: str,
    default: float | None = None,
) -> float:
    """``float(attrs[key])`` with a :class:`LogFormatError` naming file, line and attribute when
    it is missing, not a number, non-finite or beyond ``±limit``."""
    text = attrs.get(key)
    if text is None:
        if default is not None:
            return default
        raise LogFormatError(
            f"{where(source, key, line)}<{element}> has no {key!r} attribute; {fix}"
        )
    try:
        value = float(text)
    except ValueError:
        raise LogFormatError(
            f"{where(source, key, line)}<{element}> {key}={text[:40]!r} is not a number; {fix}"
        ) from None
    if not abs(value) <= limit:  # also catches nan and inf
        raise LogFormatError(
            f"{where(source, key, line)}<{element}> {key}={text[:40]!r} is non-finite or "
            f"beyond ±{limit:g}; {fix}"
        )
    return value


def scatter(
    step: np.ndarray,
    column: np.ndarray,
    values: np.ndarray,
    shape: tuple[int, int],
    fill: float = 0.0,
) -> np.ndarray:
    """``[T, N]`` float64 array holding ``values`` [R] at ``(step, column)`` [R], ``fill``
    elsewhere."""
    out = np.full(shape, fill, np.float64)
    out[step, column] = values
    return out


def records_to_log(
    source: str,
    step: np.ndarray,
    column: np.ndarray,
    valid: np.ndarray,
    *,
    x: np.ndarray,
    y: np.ndarray,
    heading: np.ndarray,
    speed: np.ndarray,
    length: np.ndarray,
    width: np.ndarray,
    **fields: Any,
) -> DrivingLog:
    """The :class:`~emdp_drive.driving_log.DrivingLog` of the file ``source`` from records at
    ``(step, column)`` [R] of the ``[T, N]`` grid that ``valid`` marks: ``x``, ``y`` [m],
    ``heading`` [rad], ``speed`` [m/s], ``length`` and ``width`` [m] are per record [R] and
    scattered onto the grid (the empty slots get
    :meth:`~emdp_drive.driving_log.DrivingLog.create`'s placeholders); ``fields`` (``ids``,
    ``dt``, ``t0``, ``ego``, ``metadata``, ``limits``...) go to ``create`` as they are."""
    shape = valid.shape
    return DrivingLog.create(
        x=scatter(step, column, x, shape),
        y=scatter(step, column, y, shape),
        heading=scatter(step, column, heading, shape),
        speed=scatter(step, column, speed, shape),
        length=scatter(step, column, length, shape, fill=1.0),
        width=scatter(step, column, width, shape, fill=1.0),
        valid=valid,
        source=source,
        **fields,
    )


def as_buffer(data: object, dtype: type) -> np.ndarray:
    """A NumPy view of an ``array.array`` (or any buffer) without copying."""
    return np.frombuffer(memoryview(data), dtype=dtype)  # type: ignore[arg-type]


def factorize(values: Any) -> tuple[list[str], np.ndarray, np.ndarray]:
    """The distinct ``values`` (as text) in order of first appearance, the record where each
    first appears ``[U]`` and the distinct index of every record ``[R]``.

    Unlike ``np.unique(values.astype(str))`` this never builds a fixed-width copy, which costs
    R x the longest id x 4 bytes (4 GB for a million rows and one id of 1,000 characters)."""
    codes: dict[str, int] = {}
    count = len(values)
    inverse = np.fromiter(
        (codes.setdefault(str(value), len(codes)) for value in values), np.int64, count=count
    )
    first = np.full(len(codes), count, np.int64)
    np.minimum.at(first, inverse, np.arange(count, dtype=np.int64))
    return list(codes), first, inverse


def read_json_file(
    path: str | os.PathLike[str], *, limits: Limits = DEFAULT_LIMITS, what: str, fix: str
) -> Any:
    """The parsed JSON document of ``path`` (plain or gzip), read and decoded within ``limits``
    (:func:`~emdp_drive._stream.read_all`, :func:`~emdp_drive._stream.parse_json`); every
    failure is a :class:`LogFormatError` naming the file and ``fix``."""
    source = str(path)
    try:
        data = read_all(path, limits=limits, what=what)
    except (EOFError, OSError, zlib.error) as exc:
        raise LogFormatError(f"{source}: unreadable or truncated ({exc}); {fix}") from None
    return parse_json(data, source, None, fix, limits=limits)
