// The PCL io module (pcl_io_api.hpp): PCL's PCD reader, its exceptions caught, its own messages on
// stderr silenced (segcat reports one line naming the file).
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "pcl_io/pcl_io_api.hpp"

namespace {

using segcat::pcl_io::Api;

// Runs a PCDReader call with PCL's own messages silenced (once) and its exceptions caught: their
// message in `error`, status −1.
template <class Call>
int guarded(std::string& error, Call&& call) {
  static const bool quiet = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)quiet;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  try {
    return call(pcl::PCDReader(), origin, orientation, version);
  } catch (const std::exception& e) {
    error = e.what();
    return -1;
  }
}

int readHeader(const std::string& file, pcl::PCLPointCloud2& cloud, int& data_type,
               unsigned int& data_index, std::string& error) {
  return guarded(error, [&](pcl::PCDReader reader, auto& origin, auto& orientation, int& version) {
    return reader.readHeader(file, cloud, origin, orientation, version, data_type, data_index);
  });
}

int read(const std::string& file, pcl::PCLPointCloud2& cloud, std::string& error) {
  return guarded(error, [&](pcl::PCDReader reader, auto& origin, auto& orientation, int& version) {
    return reader.read(file, cloud, origin, orientation, version);
  });
}

const Api kApi{segcat::pcl_io::kAbiVersion, readHeader, read};

}  // namespace

extern "C" __attribute__((visibility("default"))) const Api* segcat_pcl_io_api() {
  return &kApi;
}
