"""``@kernel``: how hdsim's compiled functions are made, without numba's Python wrappers.

numba gives every function it compiles two wrappers so that Python can call it: one that
unboxes each argument from its Python object (for a kernel taking the plant's thirty arrays,
ten times the kernel's own code) and one for C. Inside the compiled loop nothing goes
through them, yet LLVM optimizes and emits both for every kernel, and again in every caller
that links it. A ``@kernel`` is compiled without them for the compiled code that calls it;
called from Python (the parts' classes, the tests, the environment) it runs a twin of the
same function compiled with them, made on the first such call and cached in files of its
own. With the thin dispatches inlined and a few slice assignments written as loops, a cold
compile of the loop takes about half the time (docs/PERFORMANCE.md, "The first compare").
"""

from __future__ import annotations

import types as pytypes

from numba import njit, types
from numba.core import cgutils
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher
from numba.extending import intrinsic
from numba.np.arrayobj import make_array

WITHOUT_WRAPPERS = {"nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}


class Kernel(CPUDispatcher):
    """A numba dispatcher whose compiled code has no Python wrappers; Python calls go to
    ``from_python``."""

    _from_python = None

    @property
    def from_python(self) -> CPUDispatcher:
        """The same function compiled to be called from Python (``<name>_from_python`` in
        numba's cache)."""
        if self._from_python is None:
            f = self.py_func
            twin = pytypes.FunctionType(f.__code__, f.__globals__, f.__name__, f.__defaults__,
                                      f.__closure__)
            twin.__qualname__, twin.__module__ = f"{f.__qualname__}_from_python", f.__module__
            twin.__doc__ = f.__doc__
            self._from_python = njit(cache=not isinstance(self._cache, NullCache))(twin)
        return self._from_python

    def __call__(self, *args, **kws):
        return self.from_python(*args, **kws)

    def get_call_template(self, args, kws):
        """As numba's, for the arguments' types without their constant values: numba would
        compile ``f(x, 1)`` and ``f(x, -1)`` once each. So a kernel cannot need an argument's
        value at compile time (``numba.literally``, a mixed tuple indexed by an argument):
        use ``@njit`` for such a function."""
        return super().get_call_template([types.unliteral(a) for a in args],
                                         {k: types.unliteral(v) for k, v in kws.items()})


def kernel(function=None, *, cache: bool = True, inline: bool = False):
    """``@kernel``: ``function`` compiled by numba without Python wrappers, cached unless
    ``cache`` is false (generated code has no file to cache in), inlined into its callers
    by numba (not only by LLVM) if ``inline``: for a thin dispatch, whose own library would
    cost as much as what it calls."""
    options = {**WITHOUT_WRAPPERS, "inline": "always" if inline else "never"}

    def compiled(f):
        dispatcher = Kernel(py_func=f, locals={}, targetoptions=options)
        if cache:
            dispatcher.enable_caching()
        return dispatcher

    return compiled if function is None else compiled(function)


@intrinsic
def borrowed(typingctx, value):
    """``value`` (an array, or a tuple of them, nested) with every array's reference count
    dropped: the same arrays, whose memory the caller keeps alive. numba counts a reference
    on each array of a tuple whenever a kernel takes it as an argument or reads it from a
    tuple, and releases it after, with an atomic add and subtract (NRT_incref, NRT_decref) on
    the array's meminfo; an array without one (as ``numba.carray`` makes) skips both. The
    loop's bundle holds about 150 arrays that live in Python for the whole call
    (docs/PERFORMANCE.md, "Performance v4, third round")."""
    def codegen(context, builder, signature, args):
        out = _without_meminfo(context, builder, signature.args[0], args[0])
        context.nrt.incref(builder, signature.return_type, out)   # the rest: a new reference
        return out

    return value(value), codegen


def _without_meminfo(context, builder, typ, value):
    if isinstance(typ, types.Array):
        array = make_array(typ)(context, builder, value=value)
        array.meminfo = cgutils.get_null_value(array.meminfo.type)
        return array._getvalue()
    if isinstance(typ, types.BaseTuple):
        for i, member in enumerate(typ):
            inner = _without_meminfo(context, builder, member, builder.extract_value(value, i))
            value = builder.insert_value(value, inner, i)
    return value
