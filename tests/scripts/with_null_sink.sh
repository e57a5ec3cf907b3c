#!/usr/bin/env bash
# Run a command with a private PulseAudio server whose default sink is a null sink (ENVIRONMENT.md),
# so QtMultimedia sees "Null Output" and QAudioSink.processedUSecs() advances in real time.
#
#   tests/scripts/with_null_sink.sh .venv/bin/python -m pytest tests -k "playback or audio" -q
#
# The server lives in a fresh XDG_RUNTIME_DIR (it never touches another session's server) and is
# stopped when the command ends, whatever its exit status; the command's status is returned.
# Without pulseaudio installed the command runs as it is (the audio tests then skip, saying why).
set -uo pipefail

if [ "$#" -eq 0 ]; then
    echo "usage: $0 COMMAND [ARGS...]" >&2
    exit 2
fi
if ! command -v pulseaudio >/dev/null 2>&1 || ! command -v pactl >/dev/null 2>&1; then
    echo "with_null_sink.sh: pulseaudio/pactl not found; running without a null sink" >&2
    exec "$@"
fi

runtime_dir=$(mktemp -d "${TMPDIR:-/tmp}/null-sink.XXXXXX")
chmod 700 "$runtime_dir"
export XDG_RUNTIME_DIR="$runtime_dir"
unset PULSE_SERVER

cleanup() {
    pactl exit >/dev/null 2>&1 || true
    # wait for the daemon to go (at most 2 s), then remove its runtime directory
    for _ in $(seq 20); do
        [ -S "$runtime_dir/pulse/native" ] || break
        sleep 0.1
    done
    rm -rf "$runtime_dir"
}
trap cleanup EXIT

if ! pulseaudio -n --daemonize=yes --exit-idle-time=-1 --log-target=stderr \
        --load=module-native-protocol-unix \
        --load="module-null-sink sink_name=nullsink" 2>"$runtime_dir/pulseaudio.log"; then
    echo "with_null_sink.sh: pulseaudio did not start:" >&2
    cat "$runtime_dir/pulseaudio.log" >&2
    exit 3
fi
ok=0
for _ in $(seq 50); do
    if pactl info >/dev/null 2>&1; then ok=1; break; fi
    sleep 0.1
done
if [ "$ok" != 1 ]; then
    echo "with_null_sink.sh: pulseaudio did not answer within 5 s" >&2
    exit 3
fi
export VISEME_NULL_SINK=1
"$@"
