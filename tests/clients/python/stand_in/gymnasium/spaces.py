"""Box and Dict of the Gymnasium stand-in: only their constructors, which tevir.Env calls."""


class Box:
    def __init__(self, low, high, shape=None, dtype=None, seed=None):
        self.low, self.high, self.shape, self.dtype = low, high, tuple(shape), dtype


class Dict:
    def __init__(self, spaces, seed=None):
        self.spaces = dict(spaces)
