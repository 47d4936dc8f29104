"""Test module whose class lacks the allocator's methods."""


class Empty:
    pass
