// A design point: an ordering of the configured elements (for the paper, the ten outfield
// uniform numbers 2..11). The element at rank 1 gets the best heterogeneous player type.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace dca {

using Element = int;

class DesignPoint {
 public:
  DesignPoint() = default;
  // Takes the order as given; use Parse or Validate to check it against the elements.
  explicit DesignPoint(std::vector<Element> order) : order_(std::move(order)) {}

  // Parses "11 2 3 10 ..." (spaces or commas) and checks it is a permutation of `elements`.
  // Throws std::invalid_argument naming the problem.
  static DesignPoint Parse(std::string_view text, const std::vector<Element>& elements);

  // Throws std::invalid_argument unless the order is a permutation of `elements`.
  void Validate(const std::vector<Element>& elements) const;

  size_t size() const { return order_.size(); }
  const std::vector<Element>& order() const { return order_; }
  Element at_rank(int rank) const { return order_.at(rank - 1); }
  // Rank (1-based) of `element`; throws std::out_of_range if absent.
  int rank_of(Element element) const;

  // The design point with `element` taken out and re-inserted at `rank` (1-based).
  DesignPoint WithMoved(Element element, int rank) const;
  // The design point with the ranks of elements `a` and `b` exchanged.
  DesignPoint WithSwapped(Element a, Element b) const;

  // Space-separated, as the paper prints it: "11 2 3 10 9 6 4 5 7 8".
  std::string ToString() const;

  friend bool operator==(const DesignPoint&, const DesignPoint&) = default;
  friend auto operator<=>(const DesignPoint&, const DesignPoint&) = default;

 private:
  std::vector<Element> order_;
};

}  // namespace dca
