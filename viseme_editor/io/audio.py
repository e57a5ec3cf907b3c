"""Loading speech recordings: every failure is an InputError that names the file and the problem.

``is_audio_file(path)`` says whether a file is to be read as audio (its first bytes, else its
extension): the one test the editor's File > Open and the command line share.

``load_audio(path)`` reads any format soundfile (libsndfile 1.2) reads: WAV, FLAC, OGG/Vorbis, Opus,
MP3, AIFF ... into an :class:`Audio` of float32 samples shaped ``(n_frames, channels)``.

libsndfile's own messages ("Format not recognised.", "System error.", "flac decoder lost sync") do not
tell a user what to do, so each failure is translated: missing file, a directory, an empty file, a
file that is not audio, a damaged or truncated file, a file with no samples, samples that are not
finite numbers. A truncated WAV is not an error to libsndfile (it quietly reads what is there); here
it is, because half a line of dialogue aligned as if it were the whole line is worse than a message.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from viseme_editor.core.errors import InputError

from viseme_editor.core.audio import Audio

__all__ = ["AUDIO_EXTENSIONS", "is_audio_file", "load_audio"]

# Extensions taken as audio when the content does not say (libsndfile reads all of these).
AUDIO_EXTENSIONS = frozenset({".wav", ".wave", ".flac", ".ogg", ".oga", ".opus", ".mp3", ".aif", ".aiff", ".aifc",
                              ".au", ".snd", ".caf", ".w64", ".rf64", ".voc", ".sd2", ".wv"})
# How the formats libsndfile reads begin (RIFF/RIFX/RF64 WAV, FLAC, Ogg, ID3-tagged MP3, AIFF, AU,
# CAF, WavPack, Sony Wave64).
_AUDIO_MAGIC = (b"RIFF", b"RIFX", b"RF64", b"fLaC", b"OggS", b"ID3", b"FORM", b".snd", b"caff", b"wvpk", b"riff")
_TEXT_BOMS = (b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff")


def is_audio_file(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` should be read as audio: by its first bytes, else by its extension.

    A file that starts like text (a BOM, or printable UTF-8) is no audio whatever its extension;
    pipes and devices are never opened here (reading one could block): they are not audio."""
    p = Path(os.fspath(path))
    head = b""
    try:
        if not p.is_file():
            return False
        with open(p, "rb") as fh:
            head = fh.read(16)
    except OSError:
        pass
    if head.startswith(_TEXT_BOMS):  # FF FE is no MP3 frame here
        return False
    if head and _sniff_audio(head):
        return True
    if head and head.strip(b"\x00") and _looks_like_text(head):
        return False
    return p.suffix.lower() in AUDIO_EXTENSIONS


def _sniff_audio(head: bytes) -> bool:
    if head.startswith(_AUDIO_MAGIC):
        return True
    # an MPEG audio frame (MP3 without an ID3 tag): 11 sync bits and a valid layer
    return len(head) >= 2 and head[0] == 0xFF and (head[1] & 0xE0) == 0xE0 and (head[1] & 0x06) != 0


def _looks_like_text(head: bytes) -> bool:
    try:
        head.decode("utf-8")
    except UnicodeDecodeError as e:
        if e.start < len(head) - 3:  # not just a character cut at the end of the sample
            return False
    return all(b >= 0x20 or b in b"\t\r\n" for b in head)


# "data : 44100 (should be 22028)": libsndfile's log when the data chunk is longer than the file.
_SHORT_CHUNK = re.compile(r"^\s*(data|SSND)\s*:\s*(\d+)\s*\(should be (\d+)\)", re.MULTILINE)
# Streaming writers leave a placeholder length in the header; that is not truncation.
_PLACEHOLDER_LENGTHS = {0, 0xFFFFFFFF, 0x7FFFFFFF, 0xFFFFFFFF - 1}


def _translate(message: str) -> str:
    m = message.lower()
    if "format not recognised" in m or "unknown format" in m:
        return "not an audio file (the format was not recognised)"
    if "unimplemented format" in m or "unsupported" in m:
        return "not a readable audio file (unknown or unsupported encoding, or the header is damaged)"
    if "malformed" in m or "no 'data' chunk" in m or "lost sync" in m or "short count" in m:
        return "the audio data is damaged or truncated"
    if "does not exist" in m or "not a regular file" in m:
        return "not a readable audio file (no audio stream found; the file may be truncated or damaged)"
    if "system error" in m:
        return "the file could not be opened"
    return f"the audio could not be read ({message.strip().rstrip('.')})"


def load_audio(path: str | os.PathLike[str]) -> Audio:
    """Read a recording. Raises :class:`InputError` naming the file and the problem on any failure."""
    import soundfile as sf

    try:
        path_str = os.fspath(path)
    except TypeError:
        raise InputError(None, f"an audio file path is needed, got {type(path).__name__}") from None
    if not path_str:
        raise InputError(None, "no audio file was given (empty path)")
    if not os.path.exists(path_str):
        raise InputError(path_str, "audio file not found")
    if os.path.isdir(path_str):
        raise InputError(path_str, "is a directory, not an audio file")
    if not os.path.isfile(path_str):
        # a pipe or device would block the read (or never end)
        raise InputError(path_str, "is not a regular file (a pipe or a device?)")
    try:
        size = os.path.getsize(path_str)
        with open(path_str, "rb"):
            pass
    except PermissionError:
        raise InputError(path_str, "cannot be read (permission denied)") from None
    except OSError as exc:
        raise InputError(path_str, f"cannot be read ({exc.strerror or exc})") from None
    if size == 0:
        raise InputError(path_str, "the file is empty (0 bytes)")

    try:
        with sf.SoundFile(path_str) as f:
            declared = f.frames
            rate = f.samplerate
            channels = f.channels
            log = f.extra_info or ""
            try:
                data = f.read(dtype="float32", always_2d=True)
            except (sf.SoundFileError, RuntimeError, MemoryError, ValueError) as exc:
                raise InputError(path_str, f"the audio data is damaged or truncated ({_clean(exc)})") from None
    except InputError:
        raise
    except (sf.SoundFileError, RuntimeError, TypeError, ValueError, OSError) as exc:
        raise InputError(path_str, _translate(_clean(exc))) from None

    if rate <= 0 or channels <= 0:
        raise InputError(path_str, f"the header is damaged (sample rate {rate}, {channels} channels)")
    for _chunk, stated, actual in _SHORT_CHUNK.findall(log):
        stated, actual = int(stated), int(actual)
        if stated not in _PLACEHOLDER_LENGTHS and stated > actual:
            raise InputError(
                path_str,
                f"the file is truncated: the header promises {stated} bytes of audio but only {actual} are present "
                f"({actual / max(stated, 1):.0%})",
            )
    if data.shape[0] == 0:
        if declared > 0:
            raise InputError(path_str, "the audio data is damaged or truncated (no samples could be decoded)")
        raise InputError(path_str, "contains no audio samples (zero length)")
    if 0 < declared < (1 << 62) and data.shape[0] < declared * 0.99 - 1:
        raise InputError(
            path_str,
            f"the file is truncated: {data.shape[0]} of {declared} sample frames could be decoded",
        )
    if not np.isfinite(data).all():
        raise InputError(path_str, "contains invalid sample values (NaN or infinity)")
    return Audio(data, rate, path_str)


def _clean(exc: BaseException) -> str:
    """libsndfile's message without the "Error opening 'path': " prefix."""
    msg = str(exc)
    msg = re.sub(r"^Error opening .*?: ", "", msg)
    msg = re.sub(r"^Error\s*:\s*", "", msg)
    return msg.strip()
