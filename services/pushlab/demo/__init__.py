"""``pushlab demo``: the whole system on loopback, one scenario, one results table, recordings."""
