"""Push recovery: detection, the strategies, the supervisor that chooses between them, and the analytic bounds."""
