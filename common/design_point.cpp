#include "common/design_point.h"

#include <algorithm>
#include <charconv>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace dca {

DesignPoint DesignPoint::Parse(std::string_view text, const std::vector<Element>& elements) {
  std::vector<Element> order;
  size_t i = 0;
  while (i < text.size()) {
    if (text[i] == ' ' || text[i] == ',' || text[i] == '\t') {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && text[end] != ' ' && text[end] != ',' && text[end] != '\t') {
      ++end;
    }
    std::string_view token = text.substr(i, end - i);
    Element value = 0;
    auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (ec != std::errc() || ptr != token.data() + token.size()) {
      throw std::invalid_argument("design point: '" + std::string(token) +
                                  "' is not an integer element");
    }
    order.push_back(value);
    i = end;
  }
  DesignPoint point(std::move(order));
  point.Validate(elements);
  return point;
}

void DesignPoint::Validate(const std::vector<Element>& elements) const {
  const std::set<Element> allowed(elements.begin(), elements.end());
  std::set<Element> seen;
  for (Element e : order_) {
    if (!allowed.contains(e)) {
      throw std::invalid_argument("design point '" + ToString() + "': unknown element " +
                                  std::to_string(e));
    }
    if (!seen.insert(e).second) {
      throw std::invalid_argument("design point '" + ToString() + "': element " +
                                  std::to_string(e) + " appears twice");
    }
  }
  if (order_.size() != elements.size()) {
    throw std::invalid_argument("design point '" + ToString() + "': has " +
                                std::to_string(order_.size()) + " elements, expected " +
                                std::to_string(elements.size()));
  }
}

int DesignPoint::rank_of(Element element) const {
  auto it = std::find(order_.begin(), order_.end(), element);
  if (it == order_.end()) {
    throw std::out_of_range("element " + std::to_string(element) + " is not in the design point");
  }
  return static_cast<int>(it - order_.begin()) + 1;
}

DesignPoint DesignPoint::WithMoved(Element element, int rank) const {
  std::vector<Element> order = order_;
  order.erase(order.begin() + (rank_of(element) - 1));
  order.insert(order.begin() + (rank - 1), element);
  return DesignPoint(std::move(order));
}

DesignPoint DesignPoint::WithSwapped(Element a, Element b) const {
  std::vector<Element> order = order_;
  std::swap(order[rank_of(a) - 1], order[rank_of(b) - 1]);
  return DesignPoint(std::move(order));
}

std::string DesignPoint::ToString() const {
  std::ostringstream out;
  for (size_t i = 0; i < order_.size(); ++i) {
    out << (i ? " " : "") << order_[i];
  }
  return out.str();
}

}  // namespace dca
