"""A pipe or device given as an input file is refused at once instead of blocking the read."""

import os
import signal

import pytest

from viseme_editor.core.errors import InputError


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "input.fifo"
    os.mkfifo(path)
    old = signal.signal(signal.SIGALRM, lambda *_: (_ for _ in ()).throw(TimeoutError("blocked on a pipe")))
    signal.alarm(5)
    yield path
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


def test_audio_loader_refuses_a_pipe(fifo):
    from viseme_editor.io.audio import load_audio

    with pytest.raises(InputError, match="not a regular file") as err:
        load_audio(fifo)
    assert str(fifo) in str(err.value)


def test_viseme_set_loader_refuses_a_pipe(fifo):
    from viseme_editor.visemes import load_viseme_set

    with pytest.raises(InputError, match="not a regular file") as err:
        load_viseme_set(fifo)
    assert str(fifo) in str(err.value)
