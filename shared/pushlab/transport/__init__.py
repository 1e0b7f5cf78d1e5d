"""Transport: the messages of every stream, key expressions, Zenoh session helpers and the JSON codec."""
