"""The kinematic world around the engine: scenarios, controller, simulator, trials, metrics."""
