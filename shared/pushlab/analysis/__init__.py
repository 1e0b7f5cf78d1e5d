"""Analysis: stability boundaries, features, datasets and the K-means model (training, mapping, store)."""
