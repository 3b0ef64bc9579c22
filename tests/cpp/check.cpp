// cdprkit_check sha256 FILE...   one hex digest a line (cdprkit::file_sha256)
// cdprkit_check load BUNDLE      "ok NAME CABLES POINTS", or the cdprkit::Error message and exit 1
#include <cdprkit/cdprkit.hpp>

#include <cstdio>
#include <cstring>

int main(int argc, char** argv) {
    if (argc < 3) return 2;
    try {
        if (std::strcmp(argv[1], "sha256") == 0) {
            for (int i = 2; i < argc; ++i) std::printf("%s\n", cdprkit::file_sha256(argv[i]).c_str());
            return 0;
        }
        if (std::strcmp(argv[1], "load") == 0) {
            const cdprkit::Bundle b = cdprkit::Bundle::load(argv[2]);
            std::printf("ok %s %d %d\n", b.name().c_str(), b.num_cables(), b.reference_points());
            return 0;
        }
    } catch (const cdprkit::Error& exc) {
        std::printf("%s\n", exc.what());
        return 1;
    }
    return 2;
}
