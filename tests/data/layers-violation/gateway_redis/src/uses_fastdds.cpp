#include <fastdds/dds/domain/DomainParticipant.hpp>  // rule 3: vendor header
