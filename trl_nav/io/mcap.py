"""Reading ROS 2 bags in MCAP storage (``mcap`` + ``mcap-ros2-support``), with clear errors."""

from __future__ import annotations

import logging
import struct
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


class BagError(ValueError):
    """An MCAP file is missing, truncated, corrupt, or lacks the requested topic."""


def iter_messages(path: str | Path, topic: str, expect_type: str | None = None) -> Iterator[tuple[int, Any]]:
    """Yield ``(log_time_ns, decoded_message)`` of ``topic`` (a leading ``/`` is optional).

    A complete bag is read through its index, in log-time order. A bag without a readable summary (a
    recording cut short) is read record by record, and the messages before the cut are yielded, with a
    warning naming how many were recovered; a bag with none is a :class:`BagError`.

    Args:
        expect_type: the message type the caller needs (e.g. ``sensor_msgs/msg/LaserScan``); a topic of
            another type is a :class:`BagError` naming both.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    want = {topic, topic.lstrip("/"), "/" + topic.lstrip("/")}
    read_errors = (McapError, EOFError, ValueError, AssertionError, KeyError, IndexError, struct.error)
    with open(path, "rb") as f:
        try:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            summary = reader.get_summary()
        except read_errors:
            summary = None
        if summary is None:
            f.seek(0)
            yield from _recover(path, f, want, topic, expect_type, read_errors)
            return
        topics = {c.topic: summary.schemas.get(c.schema_id) for c in summary.channels.values()}
        hit = [t for t in topics if t in want]
        if not hit:
            raise BagError(f"{path}: no topic {topic!r}; topics: {', '.join(sorted(topics))}")
        schema = topics[hit[0]]
        _check_type(path, topic, schema.name if schema is not None else "?", expect_type)
        found = False
        try:
            for _schema, _channel, message, decoded in reader.iter_decoded_messages(topics=hit):
                found = True
                yield message.log_time, decoded
        except read_errors as err:
            raise BagError(f"{path}: not a readable MCAP file (truncated or corrupt?): {type(err).__name__}: "
                           f"{err}") from None
        if not found:
            raise BagError(f"{path}: no message on topic {topic!r}")


def _check_type(path: Path, topic: str, found: str, expect: str | None) -> None:
    if expect is not None and found != expect:
        raise BagError(f"{path}: topic {topic!r} carries {found}, expected {expect}")


def _recover(path: Path, f, want: set[str], topic: str, expect_type: str | None, read_errors) -> Iterator:
    """Read a bag without a usable summary record by record; stop at the first broken record."""
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    decoders: dict[int, Callable[[bytes], Any]] = {}
    count, cut = 0, None
    try:
        for record in StreamReader(f, emit_chunks=False).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                ch = channels.get(record.channel_id)
                if ch is None or ch.topic not in want:
                    continue
                if record.channel_id not in decoders:
                    schema = schemas.get(ch.schema_id)
                    _check_type(path, topic, schema.name if schema else "?", expect_type)
                    decoder = factory.decoder_for(ch.message_encoding, schema)
                    if decoder is None:
                        raise BagError(f"{path}: topic {topic!r}: no decoder for encoding {ch.message_encoding!r} "
                                       f"(schema {schema.name if schema else '?'})")
                    decoders[record.channel_id] = decoder
                yield record.log_time, decoders[record.channel_id](record.data)
                count += 1
    except BagError:
        raise
    except read_errors as err:
        cut = f"{type(err).__name__}: {err}"
    if count == 0:
        what = f" ({cut})" if cut else ""
        raise BagError(f"{path}: not a readable MCAP file (truncated or corrupt?){what}; no message on topic "
                       f"{topic!r} could be recovered")
    log.warning("%s: the bag is truncated (%s); recovered the %d message(s) of %s before the cut", path,
                cut or "no summary", count, topic)
