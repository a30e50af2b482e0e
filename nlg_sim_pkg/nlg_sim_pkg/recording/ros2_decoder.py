"""mcap_ros2's decoder for a ``ros2msg`` schema, built quietly: its vendored rosidl parser prints
"Error processing ..." to stderr before raising on schema text it cannot parse, which would
add a second line to the one-line error the tools give for bad input."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Callable
from typing import Any

from mcap.records import Schema


def decoder_for(schema: Schema) -> Callable[[bytes], Any]:
    """The decoder of CDR messages of ``schema``; raises whatever mcap_ros2 raises for bad text."""
    from mcap_ros2.decoder import DecoderFactory

    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        decoder = DecoderFactory().decoder_for("cdr", schema)
    if decoder is None:
        raise ValueError(f"no CDR decoder for schema encoding {schema.encoding!r}")
    return decoder
