"""``pushlab serve controller``: answers each robot's state with a joint command over Zenoh."""
