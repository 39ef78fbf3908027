#include "baselines/common/gradient_penalty.hpp"

#include <stdexcept>

namespace sb::baselines::common {

torch::Tensor input_gradient(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& x) {
  const torch::Tensor xi = x.detach().requires_grad_(true);
  const torch::Tensor out = f(xi);
  if (out.dim() != 2 || out.size(0) != x.size(0) || out.size(1) != 1) throw std::invalid_argument("gradient penalty: f must map [B, ...] to [B, 1]");
  // Rows are independent, so the gradient of the sum is each row's own input gradient.
  return torch::autograd::grad({out.sum()}, {xi}, {}, /*retain_graph=*/true, /*create_graph=*/true)[0];
}

torch::Tensor gradient_penalty_at(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& x, double lambda) {
  const torch::Tensor g = input_gradient(f, x).flatten(1);
  return lambda * (g.norm(2, 1) - 1.0).pow(2).mean();
}

torch::Tensor gradient_penalty(const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& a, const torch::Tensor& b,
                               double lambda) {
  if (a.sizes() != b.sizes()) throw std::invalid_argument("gradient penalty: the two batches differ in shape");
  std::vector<long> shape(a.dim(), 1);
  shape[0] = a.size(0);
  const torch::Tensor u = torch::rand(shape);
  return gradient_penalty_at(f, (u * a.detach() + (1.0 - u) * b.detach()), lambda);
}

}  // namespace sb::baselines::common
