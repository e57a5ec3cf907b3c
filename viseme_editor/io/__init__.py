"""Files in and out, no Qt: audio loading and sniffing (``audio``), alignment importers of every
supported format (``alignment``), exporters for animation tools (``export``), project and recovery
files (``project``) and the one atomic-write helper (``atomic``)."""
