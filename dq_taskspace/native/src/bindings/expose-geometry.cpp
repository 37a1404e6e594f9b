// The whole-arm rows for Python's tests (qp/constraints/whole_arm.py): the core's rows at one
// (q, v), to compare with the Python rows and with finite differences.
#include <limits>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "bindings/config.hpp"
#include "robot/geometry.hpp"

namespace dqt {

void expose_geometry(py::module_& m) {
  m.def(
      "whole_arm_rows",
      [](const py::dict& cfg, const std::vector<double>& q, const std::vector<double>& v) {
        const auto wc = read_whole_arm(cfg);
        ArmGeometry g(*wc);
        if (static_cast<int>(q.size()) != g.nq() || static_cast<int>(v.size()) != g.nv())
          throw std::invalid_argument("whole_arm_rows: q, v sizes differ from the model's");
        const int k = g.pairs(), nv = g.nv();
        py::array_t<double> A({2 * k, nv}), out({2 * k, 5});
        auto a = A.mutable_unchecked<2>();
        auto o = out.mutable_unchecked<2>();
        g.update(q.data(), v.data());
        std::vector<double> row(nv), look(nv);
        PairRow pr;
        for (int r = 0; r < k; ++r) {
          g.row(r, row.data(), look.data(), pr);
          const double lb = g.lower_bound(r);
          const PointRow* pts[2] = {&pr.witness, pr.has_look ? &pr.look : nullptr};
          for (int h = 0; h < 2; ++h) {
            const int rr = h * k + r;
            for (int c = 0; c < nv; ++c) a(rr, c) = pts[h] ? (h ? look[c] : row[c]) : 0.0;
            const double nan = std::numeric_limits<double>::quiet_NaN();
            o(rr, 0) = pr.d;
            o(rr, 1) = pts[h] ? pts[h]->ddot : nan;
            o(rr, 2) = pts[h] ? pts[h]->drift : nan;
            o(rr, 3) = lb;
            o(rr, 4) = pts[h] ? pts[h]->s : nan;
          }
        }
        return py::make_tuple(A, out);
      },
      py::arg("config"), py::arg("q"), py::arg("v"),
      "Every whole-arm pair's two rows at (q, v), rows k (witness) and P + k (look-ahead; zeros "
      "and NaN when there is none): (A (2P, nv) = n·(J_b − J_a), [d, the row's rate, its drift, "
      "bounding-sphere lower bound, the row's distance s] (2P, 5)).");
}

}  // namespace dqt
