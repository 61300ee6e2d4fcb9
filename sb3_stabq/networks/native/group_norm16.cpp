/* GroupNorm without affine, groups of 16 features, on float32 rows of 256 features (16 groups), for AVX-512 CPUs.
 *
 * Forward (thesis 3.3, eps 1e-5):  y = (x - mean_g(x)) * rstd_g,  rstd_g = 1 / sqrt(var_g(x) + eps)
 * Backward, from y and rstd:       dx = rstd_g * (dy - mean_g(dy) - y * mean_g(dy * y))
 *
 * A block of 256 features is 16 AVX-512 vectors, one per group. The 16 group sums are formed together (a
 * transposing reduction tree, sum16) instead of one horizontal reduction per group, which is what makes this faster
 * than the compiled torch formulation. Registered as the operators sb3_stabq::group_norm16 and
 * sb3_stabq::group_norm16_backward (float32, CPU); built and loaded by sb3_stabq/common/native/__init__.py, which also
 * registers their gradient and their shapes for torch.compile.
 */
#include <ATen/ATen.h>
#include <immintrin.h>
#include <torch/library.h>

#include <cstdint>
#include <tuple>

namespace {

/* v[g] for g < 16 -> the vector whose lane g is the sum of the 16 lanes of v[g]. */
static inline __m512 sum16(const __m512 v[16]) {
    __m512 pairs[8], quads[4], octs[2];
    for (int i = 0; i < 8; ++i)
        pairs[i] = _mm512_add_ps(_mm512_unpacklo_ps(v[2 * i], v[2 * i + 1]), _mm512_unpackhi_ps(v[2 * i], v[2 * i + 1]));
    for (int i = 0; i < 4; ++i) {
        __m512d a = _mm512_castps_pd(pairs[2 * i]), b = _mm512_castps_pd(pairs[2 * i + 1]);
        quads[i] = _mm512_add_ps(_mm512_castpd_ps(_mm512_unpacklo_pd(a, b)), _mm512_castpd_ps(_mm512_unpackhi_pd(a, b)));
    }
    for (int i = 0; i < 2; ++i)
        octs[i] = _mm512_add_ps(_mm512_shuffle_f32x4(quads[2 * i], quads[2 * i + 1], 0x88),
                                _mm512_shuffle_f32x4(quads[2 * i], quads[2 * i + 1], 0xDD));
    return _mm512_add_ps(_mm512_shuffle_f32x4(octs[0], octs[1], 0x88), _mm512_shuffle_f32x4(octs[0], octs[1], 0xDD));
}

/* x, y: (blocks, 256); rstd: (blocks, 16). */
void group_norm16_forward(const float *__restrict__ x, float *__restrict__ y, float *__restrict__ rstd, int64_t blocks, float eps) {
    const __m512 sixteenth = _mm512_set1_ps(1.0f / 16.0f), veps = _mm512_set1_ps(eps), one = _mm512_set1_ps(1.0f);
    for (int64_t b = 0; b < blocks; ++b) {
        const float *xb = x + 256 * b;
        float *yb = y + 256 * b, mean[16], scale[16];
        __m512 centred[16], squares[16];
        for (int g = 0; g < 16; ++g) centred[g] = _mm512_loadu_ps(xb + 16 * g);
        _mm512_storeu_ps(mean, _mm512_mul_ps(sum16(centred), sixteenth));
        for (int g = 0; g < 16; ++g) {
            centred[g] = _mm512_sub_ps(centred[g], _mm512_set1_ps(mean[g]));
            squares[g] = _mm512_mul_ps(centred[g], centred[g]);
        }
        __m512 s = _mm512_div_ps(one, _mm512_sqrt_ps(_mm512_fmadd_ps(sum16(squares), sixteenth, veps)));
        _mm512_storeu_ps(scale, s);
        _mm512_storeu_ps(rstd + 16 * b, s);
        for (int g = 0; g < 16; ++g) _mm512_storeu_ps(yb + 16 * g, _mm512_mul_ps(centred[g], _mm512_set1_ps(scale[g])));
    }
}

/* dy, y, dx: (blocks, 256); rstd: (blocks, 16). */
void group_norm16_backward(const float *__restrict__ dy, const float *__restrict__ y, const float *__restrict__ rstd, float *__restrict__ dx,
                           int64_t blocks) {
    const __m512 sixteenth = _mm512_set1_ps(1.0f / 16.0f);
    for (int64_t b = 0; b < blocks; ++b) {
        const float *dyb = dy + 256 * b, *yb = y + 256 * b;
        float *dxb = dx + 256 * b, mean_dy[16], mean_dy_y[16];
        __m512 d[16], dyy[16];
        for (int g = 0; g < 16; ++g) {
            d[g] = _mm512_loadu_ps(dyb + 16 * g);
            dyy[g] = _mm512_mul_ps(d[g], _mm512_loadu_ps(yb + 16 * g));
        }
        _mm512_storeu_ps(mean_dy, _mm512_mul_ps(sum16(d), sixteenth));
        _mm512_storeu_ps(mean_dy_y, _mm512_mul_ps(sum16(dyy), sixteenth));
        for (int g = 0; g < 16; ++g) {
            __m512 t = _mm512_fnmadd_ps(_mm512_loadu_ps(yb + 16 * g), _mm512_set1_ps(mean_dy_y[g]),
                                        _mm512_sub_ps(d[g], _mm512_set1_ps(mean_dy[g])));
            _mm512_storeu_ps(dxb + 16 * g, _mm512_mul_ps(t, _mm512_set1_ps(rstd[16 * b + g])));
        }
    }
}

std::tuple<at::Tensor, at::Tensor> forward(const at::Tensor &input, double eps) {
    TORCH_CHECK(input.scalar_type() == at::kFloat && input.size(-1) % 256 == 0, "group_norm16: float32, width a multiple of 256");
    const at::Tensor x = input.contiguous();
    at::Tensor y = at::empty_like(x);
    std::vector<int64_t> sizes = x.sizes().vec();
    sizes.back() /= 16;
    at::Tensor rstd = at::empty(sizes, x.options());
    group_norm16_forward(x.data_ptr<float>(), y.data_ptr<float>(), rstd.data_ptr<float>(), x.numel() / 256, (float)eps);
    return {y, rstd};
}

at::Tensor backward(const at::Tensor &grad, const at::Tensor &y, const at::Tensor &rstd) {
    const at::Tensor g = grad.contiguous();
    at::Tensor dx = at::empty_like(y);
    group_norm16_backward(g.data_ptr<float>(), y.data_ptr<float>(), rstd.data_ptr<float>(), dx.data_ptr<float>(), y.numel() / 256);
    return dx;
}
}  // namespace

TORCH_LIBRARY(sb3_stabq, m) {
    m.def("group_norm16(Tensor x, float eps) -> (Tensor, Tensor)");
    m.def("group_norm16_backward(Tensor grad, Tensor y, Tensor rstd) -> Tensor");
}

TORCH_LIBRARY_IMPL(sb3_stabq, CPU, m) {
    m.impl("group_norm16", &forward);
    m.impl("group_norm16_backward", &backward);
}
