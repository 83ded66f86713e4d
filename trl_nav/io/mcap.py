"""Reading ROS 2 bags in MCAP storage (``mcap`` + ``mcap-ros2-support``), with clear errors."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path


class BagError(ValueError):
    """An MCAP file is missing, truncated, corrupt, or lacks the requested topic."""


def iter_messages(path: str | Path, topic: str) -> Iterator[tuple[int, object]]:
    """Yield ``(log_time_ns, decoded_message)`` of ``topic`` (a leading ``/`` is optional)."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    if not path.exists():
        raise BagError(f"bag not found: {path}")
    want = {topic, topic.lstrip("/"), "/" + topic.lstrip("/")}
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            try:
                summary = reader.get_summary()
            except (McapError, EOFError, ValueError, AssertionError):
                summary = None  # a file without a summary (e.g. truncated): still read what is there
            if summary is not None:
                topics = {c.topic for c in summary.channels.values()}
                if not topics & want:
                    raise BagError(f"{path}: no topic {topic!r}; topics: {', '.join(sorted(topics))}")
            found = False
            for _schema, channel, message, decoded in reader.iter_decoded_messages():
                if channel.topic in want:
                    found = True
                    yield message.log_time, decoded
            if not found:
                raise BagError(f"{path}: no message on topic {topic!r}")
    except BagError:
        raise
    except (McapError, EOFError, ValueError, AssertionError, KeyError, IndexError) as err:
        raise BagError(f"{path}: not a readable MCAP file (truncated or corrupt?): {type(err).__name__}: {err}") \
            from None
