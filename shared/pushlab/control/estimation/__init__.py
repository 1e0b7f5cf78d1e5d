"""The floating-base state estimator: what the controller knows, from the sensors alone."""
