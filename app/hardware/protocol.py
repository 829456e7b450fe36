"""Framing of the ParoLab controller line protocol v2 (see ``PROTOCOL.md``).

Pure functions shared by the host driver and the emulator: no serial port, no threads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

VERSION = 2
BAUD = 115200
MAX_LINE = 256  #: bytes per line, checksum and newline included
REPLY_TIMEOUT_S = 0.100
WATCHDOG_S = 0.300
POLL_S = 0.050
FAULTS = ("NONE", "BOOT", "STOP", "WATCHDOG")  #: plus "RANGE<i>"


class ProtocolError(Exception):
    """A line that is not a valid frame (bad checksum, no seq, too long)."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


#: CRC-8 generator x^8 + x^2 + x + 1 (CRC-8/SMBUS: initial value 0, not reflected, no final
#: XOR; the CRC of ``b"123456789"`` is 0xF4). Unlike an XOR of the bytes it changes when two
#: different bytes of an ASCII line are swapped, unless they are a multiple of 127 apart.
CRC8_POLY = 0x07


def _crc8_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        c = byte
        for _ in range(8):
            c = ((c << 1) ^ CRC8_POLY) & 0xFF if c & 0x80 else (c << 1) & 0xFF
        table.append(c)
    return tuple(table)


_CRC8 = _crc8_table()


def crc8(data: bytes) -> int:
    """CRC-8 (:data:`CRC8_POLY`, MSB first, initial value 0) of ``data``."""
    c = 0
    for b in data:
        c = _CRC8[c ^ b]
    return c


def checksum(body: str) -> str:
    """Two upper-case hex digits: the CRC-8 of the bytes of ``body``."""
    return f"{crc8(body.encode('ascii')):02X}"


def frame(seq: int | str, verb: str, *args: object) -> bytes:
    """One line ``<seq> <verb> [args]*CK\\n`` as bytes."""
    body = " ".join([str(seq), verb, *(fmt(a) for a in args)])
    line = f"{body}*{checksum(body)}\n".encode("ascii")
    if len(line) > MAX_LINE:
        raise ValueError(f"frame longer than {MAX_LINE} bytes")
    return line


def fmt(value: object) -> str:
    """Numbers with enough digits for a float32 controller; everything else via str."""
    if isinstance(value, float):
        return f"{value:.7g}"
    return str(value)


@dataclass(frozen=True)
class Frame:
    seq: str  #: "0".."255", or "-" for replies to unreadable requests
    verb: str
    args: tuple[str, ...]


def parse(line: bytes | str) -> Frame:
    """Check and split one line (without or with its newline). Raises :class:`ProtocolError`."""
    if isinstance(line, bytes):
        if len(line) > MAX_LINE:
            raise ProtocolError("LONG", f"line longer than {MAX_LINE} bytes")
        try:
            text = line.decode("ascii")
        except UnicodeDecodeError:
            raise ProtocolError("CSUM", "non-ASCII bytes") from None
    else:
        text = line
    text = text.rstrip("\r\n")
    if len(text) + 1 > MAX_LINE:
        raise ProtocolError("LONG", f"line longer than {MAX_LINE} bytes")
    body, star, ck = text.rpartition("*")
    if not star or len(ck) != 2 or ck != checksum(body):
        raise ProtocolError("CSUM", "missing or wrong checksum")
    parts = body.split(" ")
    if len(parts) < 2 or not parts[1] or any(p == "" for p in parts):
        raise ProtocolError("ARGS", "expected '<seq> <VERB> [args]'")
    seq = parts[0]
    if seq != "-" and not (seq.isdigit() and 0 <= int(seq) <= 255):
        raise ProtocolError("ARGS", "seq must be 0-255")
    return Frame(seq=seq, verb=parts[1], args=tuple(parts[2:]))


def parse_float(text: str) -> float:
    """A finite float, or ValueError (``nan``/``inf`` are rejected like the firmware does)."""
    v = float(text)
    if not math.isfinite(v):
        raise ValueError("not finite")
    return v
