// A small certificate authority for DDS Security (the OMG builtin plugins of Fast DDS and Cyclone
// DDS): EC P-256 keys, X.509 v3 certificates, S/MIME-signed documents (governance, permissions) and
// a certificate revocation list, all PEM, with OpenSSL's libcrypto. Private keys are written mode 600
// (temp + fsync + rename); nothing here prints a key. Every function returns false with *error
// naming the file and the step that failed.
#pragma once

#include <string>
#include <vector>

namespace sm::pki {

// "O=<organization>,CN=<common_name>": a certificate's subject as a permissions document names it, in
// RFC 2253 order (Fast DDS 2.9 compares the text with the certificate's subject printed that way;
// "CN=..,O=.." is refused: "Cannot create participant due to initialization error").
std::string subject_name(const std::string& common_name, const std::string& organization);

// A new CA: key_path (mode 600) and its self-signed certificate cert_path, valid for `days`.
bool make_ca(const std::string& common_name, const std::string& organization, int days, const std::string& key_path,
             const std::string& cert_path, std::string* error);

// An identity certificate for common_name, signed by the CA, with the given serial: key_out (mode
// 600) and cert_out.
bool issue_identity(const std::string& ca_key, const std::string& ca_cert, const std::string& common_name, const std::string& organization,
                    long serial, int days, const std::string& key_out, const std::string& cert_out, std::string* error);

// document signed by the CA as S/MIME (detached, text: what DDS Security reads), written to out.
bool sign_document(const std::string& ca_key, const std::string& ca_cert, const std::string& document, const std::string& out,
                   std::string* error);

// Whether signed (an S/MIME file written by sign_document) verifies against ca_cert; *content is the
// signed text.
bool verify_document(const std::string& ca_cert, const std::string& signed_file, std::string* content, std::string* error);

// The CA's revocation list naming each serial, valid for `days`.
bool write_crl(const std::string& ca_key, const std::string& ca_cert, const std::vector<long>& revoked, int days, const std::string& out,
               std::string* error);

// The first 6 bytes of SHA-256 of the DER subject (CN, then O), hex: DDS Security derives a
// participant's GUID prefix from them (first bit set), and the participant with the smaller GUID
// begins the authentication handshake with another.
std::string subject_hash_hex(const std::string& common_name, const std::string& organization);

// "<base>-<n>" with the smallest n whose subject hash starts with 16 zero bits: a participant with
// that identity begins the handshake with (all but ~1 in 65536) others. Cyclone DDS 0.10 then
// proposes ECDH, which Fast DDS 2.9 accepts; when Fast DDS 2.9 begins, it proposes DH+MODP-2048-256
// and encodes the public key in a form Cyclone cannot read ("Failed to convert octet sequence to
// ASN1 integer": Fast-DDS#3802, cyclonedds#701). The ground's identity is made this way.
std::string first_in_handshake(const std::string& base, const std::string& organization);

// The serial number and subject of a certificate file ("O=SpaceMind,CN=flight").
bool read_certificate(const std::string& cert, long* serial, std::string* subject, std::string* error);

}  // namespace sm::pki
