// The little dense linear algebra the fitness model needs: symmetric matrices of a few dozen
// rows, solved and inverted in place. Not a general library: sizes are the model's parameters.
#pragma once

#include <vector>

namespace dca {

class SymmetricMatrix {
 public:
  explicit SymmetricMatrix(int size = 0) : size_(size), values_(size * size, 0.0) {}

  int size() const { return size_; }
  double& at(int row, int column) { return values_[row * size_ + column]; }
  double at(int row, int column) const { return values_[row * size_ + column]; }

  // this += scale * x x'.
  void AddOuter(const std::vector<double>& x, double scale);
  // this += scale * other.
  void Add(const SymmetricMatrix& other, double scale);

  // x' this y.
  double Quadratic(const std::vector<double>& x, const std::vector<double>& y) const;

  // The solution of (this + ridge I) x = b, by Cholesky; throws std::runtime_error if that
  // matrix is not positive definite.
  std::vector<double> Solve(const std::vector<double>& b, double ridge) const;

  // The Moore-Penrose inverse (eigenvalues below tolerance * the largest count as zero), by
  // Jacobi rotations: the model's parameters are identified only up to shifts and a scale.
  SymmetricMatrix PseudoInverse(double tolerance = 1e-9) const;

 private:
  int size_;
  std::vector<double> values_;
};

}  // namespace dca
