// The PCL io module (pcl_io_api.hpp): PCL's PCD reader, its exceptions caught, its own messages on
// stderr silenced (segcat reports one line naming the file).
#include <pcl/console/print.h>
#include <pcl/io/pcd_io.h>

#include "pcl_io/pcl_io_api.hpp"

namespace {

using segcat::pcl_io::Api;

void quiet() {
  static const bool once = [] {
    pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
    return true;
  }();
  (void)once;
}

int readHeader(const std::string& file, pcl::PCLPointCloud2& cloud, int& data_type,
               unsigned int& data_index, std::string& error) {
  quiet();
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  try {
    return pcl::PCDReader().readHeader(file, cloud, origin, orientation, version, data_type,
                                       data_index);
  } catch (const std::exception& e) {
    error = e.what();
    return -1;
  }
}

int read(const std::string& file, pcl::PCLPointCloud2& cloud, std::string& error) {
  quiet();
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  try {
    return pcl::PCDReader().read(file, cloud, origin, orientation, version);
  } catch (const std::exception& e) {
    error = e.what();
    return -1;
  }
}

const Api kApi{segcat::pcl_io::kAbiVersion, readHeader, read};

}  // namespace

extern "C" __attribute__((visibility("default"))) const Api* segcat_pcl_io_api() {
  return &kApi;
}
