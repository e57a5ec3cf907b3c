"""The value types every layer shares: timed phones and words (`alignment`), the editable viseme
track and its settings (`track`), speech samples (`audio`), the user-facing input error (`errors`)
and where the shipped resources are (`bundled`). Plain data and pure functions: no Qt, no file I/O,
and nothing here imports another package of the application."""
