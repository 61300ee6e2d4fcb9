/* The layers' float32 matrix products through oneDNN (PyTorch's mkldnn::_linear_pointwise), for x86-64 CPUs.
 *
 * Linear:           y = x W^T + b                    x (batch, in), W (out, in), b (out) or none
 * Ensemble:         y[i] = x[i] W[i] + b[i]          x (batch, in) shared or (n, batch, in), W (n, in, out), b (n, 1, out)
 * Its gradients:    dx[i] = dy[i] W[i]^T (summed over i for a shared x),   dW[i] = x[i]^T dy[i]
 *
 * Every product is one call of mkldnn::_linear_pointwise (z = a B^T on any strides: a transposed operand is a view,
 * not a copy). Registered as the operators sb3_stabq::onednn_linear, sb3_stabq::onednn_ensemble_linear,
 * sb3_stabq::onednn_ensemble_linear_backward_input and sb3_stabq::onednn_ensemble_linear_backward_weight (float32,
 * CPU); built and loaded by sb3_stabq/networks/matmul.py, which also registers their gradients and their shapes for
 * torch.compile. Operators defined here are called by a compiled graph without a return to Python.
 */
#include <ATen/ATen.h>
#include <ATen/core/dispatch/Dispatcher.h>
#include <torch/library.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace {

/* a B^T + bias through oneDNN. */
at::Tensor product(const at::Tensor& a, const at::Tensor& b, const std::optional<at::Tensor>& bias) {
    static const c10::OperatorHandle op = c10::Dispatcher::singleton().findSchemaOrThrow("mkldnn::_linear_pointwise", "");
    std::vector<c10::IValue> stack{a, b, bias, std::string("none"), c10::List<std::optional<at::Scalar>>(),
                                   std::optional<std::string>("")};
    op.callBoxed(&stack);
    return stack[0].toTensor();
}

at::Tensor member_input(const at::Tensor& x, int64_t i) { return x.dim() == 2 ? x : x[i]; }

at::Tensor ensemble_linear(const at::Tensor& x, const at::Tensor& weight, const at::Tensor& bias) {
    const int64_t n = weight.size(0);
    at::Tensor y = at::empty({n, x.size(-2), weight.size(2)}, x.options());
    for (int64_t i = 0; i < n; ++i) y[i].copy_(product(member_input(x, i), weight[i].t(), bias[i][0]));
    return y;
}

at::Tensor ensemble_linear_backward_input(const at::Tensor& grad, const at::Tensor& weight, bool shared_input) {
    const int64_t n = weight.size(0);
    if (shared_input) {
        at::Tensor dx = product(grad[0], weight[0], std::nullopt);
        for (int64_t i = 1; i < n; ++i) dx.add_(product(grad[i], weight[i], std::nullopt));
        return dx;
    }
    at::Tensor dx = at::empty({n, grad.size(1), weight.size(1)}, grad.options());
    for (int64_t i = 0; i < n; ++i) dx[i].copy_(product(grad[i], weight[i], std::nullopt));
    return dx;
}

at::Tensor ensemble_linear_backward_weight(const at::Tensor& grad, const at::Tensor& x) {
    const int64_t n = grad.size(0);
    at::Tensor dw = at::empty({n, x.size(-1), grad.size(2)}, grad.options());
    for (int64_t i = 0; i < n; ++i) dw[i].copy_(product(member_input(x, i).t(), grad[i].t(), std::nullopt));
    return dw;
}
}  // namespace

TORCH_LIBRARY_FRAGMENT(sb3_stabq, m) {
    m.def("onednn_linear(Tensor x, Tensor weight, Tensor? bias) -> Tensor");
    m.def("onednn_ensemble_linear(Tensor x, Tensor weight, Tensor bias) -> Tensor");
    m.def("onednn_ensemble_linear_backward_input(Tensor grad, Tensor weight, bool shared_input) -> Tensor");
    m.def("onednn_ensemble_linear_backward_weight(Tensor grad, Tensor x) -> Tensor");
}

TORCH_LIBRARY_IMPL(sb3_stabq, CPU, m) {
    m.impl("onednn_linear", &product);
    m.impl("onednn_ensemble_linear", &ensemble_linear);
    m.impl("onednn_ensemble_linear_backward_input", &ensemble_linear_backward_input);
    m.impl("onednn_ensemble_linear_backward_weight", &ensemble_linear_backward_weight);
}
