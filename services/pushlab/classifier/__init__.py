"""The classifier service: K-means models of gait, push level and ZMP region, served over REST
(FastAPI, ``api.py`` + ``routes/``) and Zenoh queryables (``zenoh_edge.py``). The models, their
training and their store are domain code in ``pushlab.analysis``; this package is their process edge."""
