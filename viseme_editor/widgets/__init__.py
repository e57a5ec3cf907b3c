"""Thin views over the model: each subscribes to the model's signals in its constructor and owns no document state."""
