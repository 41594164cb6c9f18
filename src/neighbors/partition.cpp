#include "neighbors/partition.hpp"

#include <zoltan.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>

namespace granmps {

namespace {

template <int D>
struct Objects {
  const std::vector<Vec<D>>* x;
  const std::vector<double>* w;
  ZOLTAN_ID_TYPE first_id;  // the global id of this process's first particle
};

template <int D>
int count(void* data, int* ierr) {
  *ierr = ZOLTAN_OK;
  return static_cast<int>(static_cast<Objects<D>*>(data)->x->size());
}

template <int D>
void list(void* data, int, int, ZOLTAN_ID_PTR gids, ZOLTAN_ID_PTR lids, int, float* weights,
          int* ierr) {
  const auto& o = *static_cast<Objects<D>*>(data);
  for (std::size_t i = 0; i < o.x->size(); ++i) {
    gids[i] = o.first_id + static_cast<ZOLTAN_ID_TYPE>(i);
    lids[i] = static_cast<ZOLTAN_ID_TYPE>(i);
    weights[i] = static_cast<float>((*o.w)[i]);
  }
  *ierr = ZOLTAN_OK;
}

template <int D>
int dimension(void*, int* ierr) {
  *ierr = ZOLTAN_OK;
  return D;
}

template <int D>
void coordinates(void* data, int, int, int n, ZOLTAN_ID_PTR, ZOLTAN_ID_PTR lids, int, double* geom,
                 int* ierr) {
  const auto& o = *static_cast<Objects<D>*>(data);
  for (int k = 0; k < n; ++k)
    for (int a = 0; a < D; ++a) geom[k * D + a] = (*o.x)[lids[k]][a];
  *ierr = ZOLTAN_OK;
}

void check(int rc, const char* what) {
  if (rc != ZOLTAN_OK && rc != ZOLTAN_WARN)
    throw std::runtime_error(std::string("Zoltan: ") + what + " failed (code " +
                             std::to_string(rc) + ")");
}

}  // namespace

template <int D>
std::vector<int> rcb_owners(const std::vector<Vec<D>>& x, const std::vector<double>& w,
                            MPI_Comm comm, std::vector<double>* boxes) {
  if (w.size() != x.size()) throw std::invalid_argument("rcb_owners: one weight per particle");
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  // Global ids: this process's particles follow those of the processes before it.
  const long long n = static_cast<long long>(x.size());
  long long before = 0;
  MPI_Exscan(&n, &before, 1, MPI_LONG_LONG, MPI_SUM, comm);
  if (rank == 0) before = 0;  // MPI_Exscan leaves rank 0's result undefined
  Objects<D> objects{&x, &w, static_cast<ZOLTAN_ID_TYPE>(before)};

  float version = 0.0f;
  check(Zoltan_Initialize(0, nullptr, &version), "Zoltan_Initialize");
  Zoltan_Struct* zz = Zoltan_Create(comm);
  if (!zz) throw std::runtime_error("Zoltan: Zoltan_Create failed");
  for (const auto& [key, value] :
       {std::pair{"DEBUG_LEVEL", "0"}, std::pair{"LB_METHOD", "RCB"},
        std::pair{"NUM_GID_ENTRIES", "1"}, std::pair{"NUM_LID_ENTRIES", "1"},
        std::pair{"OBJ_WEIGHT_DIM", "1"}, std::pair{"RETURN_LISTS", "EXPORT"},
        // The weight each process gets may exceed the mean by 1% (Zoltan's default is 10%).
        std::pair{"IMBALANCE_TOL", "1.01"}, std::pair{"RCB_REUSE", "0"},
        std::pair{"KEEP_CUTS", boxes ? "1" : "0"}})
    Zoltan_Set_Param(zz, key, value);
  Zoltan_Set_Num_Obj_Fn(zz, count<D>, &objects);
  Zoltan_Set_Obj_List_Fn(zz, list<D>, &objects);
  Zoltan_Set_Num_Geom_Fn(zz, dimension<D>, &objects);
  Zoltan_Set_Geom_Multi_Fn(zz, coordinates<D>, &objects);

  int changes = 0, gid_entries = 0, lid_entries = 0, imports = 0, exports = 0;
  ZOLTAN_ID_PTR import_gids = nullptr, import_lids = nullptr, export_gids = nullptr,
                export_lids = nullptr;
  int *import_procs = nullptr, *import_parts = nullptr, *export_procs = nullptr,
      *export_parts = nullptr;
  const int rc = Zoltan_LB_Partition(
      zz, &changes, &gid_entries, &lid_entries, &imports, &import_gids, &import_lids, &import_procs,
      &import_parts, &exports, &export_gids, &export_lids, &export_procs, &export_parts);
  std::vector<int> owners(x.size(), rank);
  if (rc == ZOLTAN_OK || rc == ZOLTAN_WARN)
    for (int k = 0; k < exports; ++k) owners[export_lids[k]] = export_procs[k];
  Zoltan_LB_Free_Part(&import_gids, &import_lids, &import_procs, &import_parts);
  Zoltan_LB_Free_Part(&export_gids, &export_lids, &export_procs, &export_parts);
  int box_rc = ZOLTAN_OK;
  if (boxes && (rc == ZOLTAN_OK || rc == ZOLTAN_WARN)) {
    int size = 1;
    MPI_Comm_size(comm, &size);
    boxes->assign(static_cast<std::size_t>(2 * D * size), 0.0);
    for (int p = 0; p < size && box_rc == ZOLTAN_OK; ++p) {
      double lo[3], hi[3];
      int dims = 0;
      box_rc = Zoltan_RCB_Box(zz, p, &dims, &lo[0], &lo[1], &lo[2], &hi[0], &hi[1], &hi[2]);
      for (int a = 0; a < D; ++a) {
        (*boxes)[static_cast<std::size_t>(2 * D * p + a)] = lo[a];
        (*boxes)[static_cast<std::size_t>(2 * D * p + D + a)] = hi[a];
      }
    }
  }
  Zoltan_Destroy(&zz);
  check(rc, "Zoltan_LB_Partition");
  check(box_rc, "Zoltan_RCB_Box");
  return owners;
}

template <int D>
int box_owner(const std::vector<double>& boxes, const Vec<D>& x) {
  const int parts = static_cast<int>(boxes.size() / (2 * D));
  int nearest = 0;
  double best = std::numeric_limits<double>::infinity();
  for (int p = 0; p < parts; ++p) {
    const double* b = boxes.data() + static_cast<std::size_t>(2 * D * p);
    double d2 = 0.0;
    for (int a = 0; a < D; ++a) {
      const double out = std::max({b[a] - x[a], x[a] - b[D + a], 0.0});
      d2 += out * out;
    }
    if (d2 == 0.0) return p;
    if (d2 < best) {
      best = d2;
      nearest = p;
    }
  }
  return nearest;
}

template std::vector<int> rcb_owners<2>(const std::vector<Vec<2>>&, const std::vector<double>&,
                                        MPI_Comm, std::vector<double>*);
template std::vector<int> rcb_owners<3>(const std::vector<Vec<3>>&, const std::vector<double>&,
                                        MPI_Comm, std::vector<double>*);
template int box_owner<2>(const std::vector<double>&, const Vec<2>&);
template int box_owner<3>(const std::vector<double>&, const Vec<3>&);

}  // namespace granmps
