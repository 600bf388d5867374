"""The build's one step beyond pyproject.toml: the Bayes-adaptive robot's loops compiled ahead of
time (:func:`hrcopt.compiled.compile_ahead`, numba.pycc) into an extension module beside their
source, so that a run loads them without numba. It is optional: without a C compiler, or with a
numba that cannot do it, the install goes on and numba compiles the loops at first use instead."""

import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

SRC = Path(__file__).resolve().parent / "src"
sys.path.insert(0, str(SRC))
from hrcopt.compiled import compile_ahead, extension_name  # noqa: E402 - from the source tree being built

#: the kernel modules compiled ahead of time, by the name of their extension
KERNELS = {extension_name(module): module for module in ["hrcopt.sim.bayes_kernels"]}


class BuildKernels(build_ext):
    """build_ext for the kernel modules: each extension is made by compile_ahead, not from C sources."""

    def build_extension(self, ext: Extension) -> None:
        module = KERNELS[ext.name]
        try:
            compile_ahead(ext.depends[0], module, self.get_ext_fullpath(ext.name))
        except Exception as error:  # noqa: BLE001 - optional: numba compiles the loops at first use instead
            print(f"hrcopt: {module}'s loops were not compiled ahead of time ({type(error).__name__}: {error}); "
                  "numba compiles them at first use instead", file=sys.stderr)


setup(
    ext_modules=[Extension(name, sources=[], optional=True, depends=[str(SRC.joinpath(*module.split(".")).with_suffix(".py"))])
                 for name, module in KERNELS.items()],
    cmdclass={"build_ext": BuildKernels},
)
