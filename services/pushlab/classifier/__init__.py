"""The classifier service: K-means models of gait, push level and ZMP region, served over REST
(FastAPI) and a Zenoh queryable. Training and the model store live here too."""
