"""Packaged experiment files of the paper's architecture comparison (Nolfi & Parisi 1997, section 6): the paper's
experiment with only the controller changed (perceptron, hidden, elman, more_sensors, more_sensors_hidden);
evolve.architectures runs them (``make architectures``)."""
