#include "master/model/symmetric_matrix.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dca {

void SymmetricMatrix::AddOuter(const std::vector<double>& x, double scale) {
  for (int i = 0; i < size_; ++i) {
    const double xi = scale * x[i];
    for (int j = 0; j < size_; ++j) {
      at(i, j) += xi * x[j];
    }
  }
}

void SymmetricMatrix::Add(const SymmetricMatrix& other, double scale) {
  for (size_t i = 0; i < values_.size(); ++i) {
    values_[i] += scale * other.values_[i];
  }
}

double SymmetricMatrix::Quadratic(const std::vector<double>& x,
                                  const std::vector<double>& y) const {
  double sum = 0.0;
  for (int i = 0; i < size_; ++i) {
    double row = 0.0;
    for (int j = 0; j < size_; ++j) {
      row += at(i, j) * y[j];
    }
    sum += x[i] * row;
  }
  return sum;
}

std::vector<double> SymmetricMatrix::Solve(const std::vector<double>& b, double ridge) const {
  const int n = size_;
  std::vector<double> l(n * n, 0.0);  // lower triangle of the Cholesky factor
  for (int j = 0; j < n; ++j) {
    double diagonal = at(j, j) + ridge;
    for (int k = 0; k < j; ++k) {
      diagonal -= l[j * n + k] * l[j * n + k];
    }
    if (!(diagonal > 0.0)) {
      throw std::runtime_error("SymmetricMatrix::Solve: the matrix is not positive definite");
    }
    l[j * n + j] = std::sqrt(diagonal);
    for (int i = j + 1; i < n; ++i) {
      double sum = at(i, j);
      for (int k = 0; k < j; ++k) {
        sum -= l[i * n + k] * l[j * n + k];
      }
      l[i * n + j] = sum / l[j * n + j];
    }
  }
  std::vector<double> x(b);
  for (int i = 0; i < n; ++i) {  // L y = b
    for (int k = 0; k < i; ++k) {
      x[i] -= l[i * n + k] * x[k];
    }
    x[i] /= l[i * n + i];
  }
  for (int i = n - 1; i >= 0; --i) {  // L' x = y
    for (int k = i + 1; k < n; ++k) {
      x[i] -= l[k * n + i] * x[k];
    }
    x[i] /= l[i * n + i];
  }
  return x;
}

SymmetricMatrix SymmetricMatrix::PseudoInverse(double tolerance) const {
  const int n = size_;
  SymmetricMatrix a = *this;
  SymmetricMatrix vectors(n);  // columns: the eigenvectors
  for (int i = 0; i < n; ++i) {
    vectors.at(i, i) = 1.0;
  }
  for (int sweep = 0; sweep < 100; ++sweep) {
    double off = 0.0, scale = 0.0;
    for (int i = 0; i < n; ++i) {
      scale += a.at(i, i) * a.at(i, i);
      for (int j = i + 1; j < n; ++j) {
        off += a.at(i, j) * a.at(i, j);
      }
    }
    if (off <= 1e-30 * std::max(scale, 1e-300)) {
      break;
    }
    for (int p = 0; p < n; ++p) {
      for (int q = p + 1; q < n; ++q) {
        if (a.at(p, q) == 0.0) {
          continue;
        }
        const double theta = (a.at(q, q) - a.at(p, p)) / (2.0 * a.at(p, q));
        const double t =
            (theta >= 0.0 ? 1.0 : -1.0) / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), s = t * c;
        for (int k = 0; k < n; ++k) {  // a <- a J
          const double akp = a.at(k, p), akq = a.at(k, q);
          a.at(k, p) = c * akp - s * akq;
          a.at(k, q) = s * akp + c * akq;
        }
        for (int k = 0; k < n; ++k) {  // a <- J' a
          const double apk = a.at(p, k), aqk = a.at(q, k);
          a.at(p, k) = c * apk - s * aqk;
          a.at(q, k) = s * apk + c * aqk;
        }
        for (int k = 0; k < n; ++k) {
          const double vkp = vectors.at(k, p), vkq = vectors.at(k, q);
          vectors.at(k, p) = c * vkp - s * vkq;
          vectors.at(k, q) = s * vkp + c * vkq;
        }
      }
    }
  }
  double largest = 0.0;
  for (int i = 0; i < n; ++i) {
    largest = std::max(largest, std::abs(a.at(i, i)));
  }
  SymmetricMatrix inverse(n);
  for (int k = 0; k < n; ++k) {
    const double eigenvalue = a.at(k, k);
    if (!(eigenvalue > tolerance * largest)) {
      continue;
    }
    for (int i = 0; i < n; ++i) {
      for (int j = 0; j < n; ++j) {
        inverse.at(i, j) += vectors.at(i, k) * vectors.at(j, k) / eigenvalue;
      }
    }
  }
  return inverse;
}

}  // namespace dca
