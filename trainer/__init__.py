"""needsbot trainer: experiments on the shared C core (through cffi)."""
