import numpy as np
import pytest
from scipy import integrate

from soilsph.engine.kernels import KERNELS


@pytest.mark.parametrize("name", sorted(KERNELS))
@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_is_normalised(name, dim):
    k = KERNELS[name]
    h = 0.7
    if dim == 1:
        total = 2 * integrate.quad(lambda r: k.value(r, h, 1), 0, k.support * h, limit=200)[0]
    else:
        total = integrate.quad(lambda r: 2 * np.pi * r * k.value(r, h, 2), 0, k.support * h, limit=200)[0]
    assert abs(total - 1) < 1e-10


@pytest.mark.parametrize("name", sorted(KERNELS))
@pytest.mark.parametrize("dim", [1, 2])
def test_gradient_matches_the_kernel(name, dim):
    k = KERNELS[name]
    h = 0.7
    r = np.linspace(0.05, k.support * h * 0.999, 200)
    eps = 1e-6
    numeric = -(k.value(r + eps, h, dim) - k.value(r - eps, h, dim)) / (2 * eps) / r
    assert np.allclose(k.minus_gradient_over_r(r, h, dim), numeric, rtol=1e-5, atol=1e-8)


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_kernel_vanishes_beyond_support(name):
    k = KERNELS[name]
    assert k.value(k.support * 1.0001, 1.0, 2) == 0.0
    assert k.minus_gradient_over_r(k.support * 1.0001, 1.0, 2) == 0.0
