"""Errors a user can act on: bad input (with the key path) and a simulation that blew up."""


class InputError(ValueError):
    """Bad user input. `path` is the dotted key (e.g. ``dem.materials.ysz.poisson_ratio``)."""

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)

    def __reduce__(self):
        return (InputError, (self.path, self.message))


class BlowUpError(RuntimeError):
    """The integration became unphysical (NaN, overlap beyond the allowed fraction of a radius)."""

    def __init__(self, step: int, time_s: float, particle: int, reason: str):
        self.step = step
        self.time_s = time_s
        self.particle = particle
        self.reason = reason
        super().__init__(
            f"simulation blew up at step {step} (t = {time_s:.6g} s), particle {particle}: {reason}"
        )

    def __reduce__(self):
        return (BlowUpError, (self.step, self.time_s, self.particle, self.reason))
