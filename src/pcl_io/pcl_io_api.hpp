// The interface of the PCL io module (libsegcat_pcl_io.so): PCL's PCD reader, which pulls in VTK
// (~55 shared libraries whose dynamic linking cost every segcat process ~0.03 s); in the module,
// only the runs that read PCD files pay it. Built with segcat (same compiler, same PCL), so the
// table passes pcl::PCLPointCloud2 (a plain struct of vectors, defined in PCL's headers);
// kAbiVersion guards against a module of another build. No function throws: a failure returns a
// negative status with the reason in `error`.
#pragma once

#include <pcl/PCLPointCloud2.h>

#include <string>

namespace segcat::pcl_io {

inline constexpr int kAbiVersion = 1;

struct Api {
  int abi_version = kAbiVersion;
  // pcl::PCDReader::readHeader (the header into `cloud`, data sized by it): PCL's status.
  int (*readHeader)(const std::string& file, pcl::PCLPointCloud2& cloud, int& data_type,
                    unsigned int& data_index, std::string& error) = nullptr;
  // pcl::PCDReader::read: PCL's status.
  int (*read)(const std::string& file, pcl::PCLPointCloud2& cloud, std::string& error) = nullptr;
};

}  // namespace segcat::pcl_io

namespace segcat::detail {
// The PCL io module, loaded on first use (src/core/module.hpp loadModuleApi): SEGCAT_PCL_IO when
// set, else the build tree's, else the installed one. Defined in src/io/pcd.cpp.
const pcl_io::Api& pclIo();
}  // namespace segcat::detail

extern "C" const segcat::pcl_io::Api* segcat_pcl_io_api();
