"""Parameter errors (small tree, as ahrs.errors)."""


class ParamError(Exception):
    """Base of every parameter error."""


class UnknownParam(ParamError):
    pass


class ParamOutOfRange(ParamError):
    pass


class ParamTypeError(ParamError):
    pass
