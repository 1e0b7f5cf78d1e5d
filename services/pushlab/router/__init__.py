"""``pushlab serve router``: a Zenoh router written in Python, for hosts without zenohd."""
