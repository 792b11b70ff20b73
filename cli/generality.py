"""``sa-rules generate``, ``stress`` and ``tune``: how far a rule set generalises."""
