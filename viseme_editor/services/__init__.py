"""What the editor runs beside the document: `session` (open, import, save, recover), `autosave`
(the recovery file), `solve/` (the solve service: one worker thread, a solver child process) and
`playback/` (audio output, its clock, scrub grains)."""
