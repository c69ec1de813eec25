"""The readable references of the compiled kernels (simulation.kernels), one module per kernel
module: each states its kernels' algorithm plainly (numpy array programs, Python loops, networkx,
scipy or shapely), and every kernel test compares the kernels with it, bit for bit.

Their transcendental functions come from :mod:`tests.references.libm` (the C library's, as the
kernels use), never numpy's, whose AVX-512 versions differ in the last bit.
"""
