"""The ``sa-rules`` command: parse, call the engine and the simulator, render."""
