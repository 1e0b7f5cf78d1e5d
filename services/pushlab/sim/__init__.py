"""``pushlab serve sim``: the MuJoCo plant as a Zenoh service (no control law)."""
