"""The views and the main window: each subscribes to the model's signals in its constructor and owns
no document state; graphics items emit what the user asked for, and `track_controller` turns it
into document commands."""
