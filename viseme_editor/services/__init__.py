"""Services the editor runs beside the document: the solve runner (worker thread), audio playback."""
