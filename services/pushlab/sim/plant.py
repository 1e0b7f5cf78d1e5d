"""The sim worker's view of the core: one episode's world and logger, stepped by commands.

It is the core's ``EpisodePlant`` (the same one the in-process ``Episode`` steps), so the sim
worker performs exactly the same world operations and log rows and gives the same
``trajectory_sha256``.
"""

from pushlab.episode.runner import EpisodePlant as Plant

__all__ = ["Plant"]
