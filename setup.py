"""Build of the optional C step kernel (everything else is declared in pyproject.toml).

``wheelchair_env/_step_kernel.c`` computes the env's per-step outputs; it is ``optional``:
where no C compiler is available the install goes on without it and the env runs its Python
path, which gives the same numbers bit for bit. Compiled without floating-point contraction
(no fused multiply-add) and without fast-math, so that its arithmetic is the Python path's.
"""

import numpy
from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext


class BuildExt(build_ext):
    """IEEE arithmetic as Python's: no contraction into fused multiply-adds, no fast-math
    (placed after any CFLAGS, so a ``-ffast-math`` there is undone for this file)."""

    def build_extensions(self) -> None:
        kind = self.compiler.compiler_type
        flags = (["-ffp-contract=off", "-fno-fast-math"] if kind == "unix"
                 else ["/fp:precise"] if kind == "msvc" else [])
        for ext in self.extensions:
            ext.extra_compile_args = [*ext.extra_compile_args, *flags]
        super().build_extensions()


setup(
    ext_modules=[
        Extension(
            "wheelchair_env._step_kernel",
            ["wheelchair_env/_step_kernel.c"],
            include_dirs=[numpy.get_include()],
            optional=True,
        )
    ],
    cmdclass={"build_ext": BuildExt},
)
