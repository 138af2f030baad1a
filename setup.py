"""Build of the two optional C kernels (everything else is declared in pyproject.toml).

``wheelchair_env/_step_kernel.c`` computes the env's per-step outputs and
``controllers/_paper_kernel.c`` one step of the paper's controller. Both are ``optional``:
where no C compiler is available the install goes on without them and the env and the
controller run their Python paths, which give the same numbers bit for bit. Compiled without
floating-point contraction (no fused multiply-add) and without fast-math, so that their
arithmetic is the Python paths'.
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
        ),
        Extension(
            "controllers._paper_kernel",
            ["controllers/_paper_kernel.c"],
            include_dirs=[numpy.get_include()],
            optional=True,
        ),
    ],
    cmdclass={"build_ext": BuildExt},
)
