"""Borrowed views of the kernel's arrays: the same memory without numba's reference count.

numba counts the references to an array's buffer (NRT) atomically: every view the kernel
takes of its arrays (``st[S_REF:S_REF_END]``, ``scratch[W_F:W_F_END]``, ...) and every
array a stage binds is an increment and a decrement, and the pruning of those pairs gives
up on code with many branches, as the control step is.  Measured on the control step
before the stages were split: more than half of its time.  A borrowed view has no owner
(its meminfo is null), so those counts cost a null test instead of an atomic operation.

Safe because the caller owns the arrays and keeps them for the whole call, and no view of
them outlives it (the kernels store no array anywhere).  Only for C-contiguous arrays
(refused when the kernel is compiled otherwise).
"""
from numba import carray, njit, types
from numba.core.errors import TypingError
from numba.extending import intrinsic


@intrinsic
def _data_pointer(typingctx, arr):
    """The data pointer of a C-contiguous array, typed as a pointer to its elements."""
    if not isinstance(arr, types.Array) or arr.layout != "C":
        raise TypingError(f"borrow: a C-contiguous array is needed, got {arr}")
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context, builder, signature, args):
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@njit(cache=True, inline="always")
def borrow(a):
    """A view of ``a`` (same shape, same memory) that numba does not reference-count."""
    return carray(_data_pointer(a), a.shape)
