"""Document model: pure Python, no widgets."""
