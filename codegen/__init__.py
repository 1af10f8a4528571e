"""eadrc.codegen — C99 code of the discrete controller step, printed from the design stage's step program.

::

    files = emit(dd, name="eadrc_ctrl", precision="double")   # pure: {filename: text}
    write(files, "out/")                                      # the file-writing step
"""

from .files import write
from .printer import PRECISIONS, CExpr, ConstantFormat, Tracer
from .source import C_FLAGS, emit

__all__ = ["emit", "write", "C_FLAGS", "PRECISIONS", "ConstantFormat", "CExpr", "Tracer"]
