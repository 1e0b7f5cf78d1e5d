"""The controller core: pattern (preview control + footsteps), posture (leg IK + gravity), stabiliser, recovery."""
