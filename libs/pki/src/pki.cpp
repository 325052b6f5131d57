#include "spacemind/pki/pki.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/sha.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>

#include <memory>

#include "spacemind/atomic_file.hpp"

namespace sm::pki {

namespace {

template <class T, void (*F)(T*)>
struct Free {
  void operator()(T* p) const { F(p); }
};
using Key = std::unique_ptr<EVP_PKEY, Free<EVP_PKEY, EVP_PKEY_free>>;
using Cert = std::unique_ptr<X509, Free<X509, X509_free>>;
using Bio = std::unique_ptr<BIO, Free<BIO, BIO_free_all>>;
using Crl = std::unique_ptr<X509_CRL, Free<X509_CRL, X509_CRL_free>>;
using P7 = std::unique_ptr<PKCS7, Free<PKCS7, PKCS7_free>>;

bool fail(std::string* error, const std::string& what) {
  std::string detail;
  for (unsigned long e = ERR_get_error(); e; e = ERR_get_error()) {
    char buf[256];
    ERR_error_string_n(e, buf, sizeof buf);
    detail += std::string(detail.empty() ? "" : "; ") + buf;
  }
  if (error) *error = what + (detail.empty() ? "" : " (" + detail + ")");
  return false;
}

std::string bio_text(BIO* b) {
  BUF_MEM* m = nullptr;
  BIO_get_mem_ptr(b, &m);
  return m ? std::string(m->data, m->length) : std::string();
}

bool save(const std::string& path, const std::string& text, bool secret, std::string* error) {
  if (!files::write_atomic(path, text, error)) return false;
  if (secret && ::chmod(path.c_str(), 0600) != 0) return fail(error, "cannot make " + path + " private");
  return true;
}

Key load_key(const std::string& path, std::string* error) {
  Bio b(BIO_new_file(path.c_str(), "r"));
  Key k(b ? PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!k) fail(error, "cannot read the private key " + path);
  return k;
}

Cert load_cert(const std::string& path, std::string* error) {
  Bio b(BIO_new_file(path.c_str(), "r"));
  Cert c(b ? PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr) : nullptr);
  if (!c) fail(error, "cannot read the certificate " + path);
  return c;
}

bool add_ext(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (!ext) return false;
  const bool ok = X509_add_ext(cert, ext, -1) == 1;
  X509_EXTENSION_free(ext);
  return ok;
}

std::string pem_key(EVP_PKEY* k) {
  Bio b(BIO_new(BIO_s_mem()));
  PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr);
  return bio_text(b.get());
}

std::string pem_cert(X509* c) {
  Bio b(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509(b.get(), c);
  return bio_text(b.get());
}

// A certificate for key, subject CN/O, signed by signer_key; issuer null: self-signed (a CA).
Cert make_cert(EVP_PKEY* key, const std::string& cn, const std::string& org, long serial, int days, X509* issuer, EVP_PKEY* signer_key) {
  Cert c(X509_new());
  if (!c) return nullptr;
  X509_set_version(c.get(), 2);
  ASN1_INTEGER_set(X509_get_serialNumber(c.get()), serial);
  X509_gmtime_adj(X509_getm_notBefore(c.get()), -3600);  // an hour of clock skew between hosts
  X509_gmtime_adj(X509_getm_notAfter(c.get()), static_cast<long>(days) * 86400);
  X509_set_pubkey(c.get(), key);
  X509_NAME* name = X509_get_subject_name(c.get());
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(org.c_str()), -1, -1, 0);
  X509_set_issuer_name(c.get(), issuer ? X509_get_subject_name(issuer) : name);
  X509* iss = issuer ? issuer : c.get();
  const bool ca = issuer == nullptr;
  if (!add_ext(c.get(), iss, NID_basic_constraints, ca ? "critical,CA:TRUE" : "critical,CA:FALSE") ||
      !add_ext(c.get(), iss, NID_key_usage,
               ca ? "critical,keyCertSign,cRLSign,digitalSignature" : "critical,digitalSignature,keyAgreement") ||
      !add_ext(c.get(), iss, NID_subject_key_identifier, "hash") || (!ca && !add_ext(c.get(), iss, NID_authority_key_identifier, "keyid")))
    return nullptr;
  if (X509_sign(c.get(), signer_key, EVP_sha256()) <= 0) return nullptr;
  return c;
}

}  // namespace

// RFC 2253 order (the last RDN first), as Fast DDS prints the certificate's subject to compare it.
std::string subject_name(const std::string& common_name, const std::string& organization) {
  return "O=" + organization + ",CN=" + common_name;
}

bool make_ca(const std::string& common_name, const std::string& organization, int days, const std::string& key_path,
             const std::string& cert_path, std::string* error) {
  Key key(EVP_EC_gen("P-256"));
  if (!key) return fail(error, "cannot make the CA's key");
  Cert cert = make_cert(key.get(), common_name, organization, 1, days, nullptr, key.get());
  if (!cert) return fail(error, "cannot make the CA's certificate");
  return save(key_path, pem_key(key.get()), true, error) && save(cert_path, pem_cert(cert.get()), false, error);
}

bool issue_identity(const std::string& ca_key, const std::string& ca_cert, const std::string& common_name, const std::string& organization,
                    long serial, int days, const std::string& key_out, const std::string& cert_out, std::string* error) {
  Key signer = load_key(ca_key, error);
  Cert issuer = load_cert(ca_cert, error);
  if (!signer || !issuer) return false;
  Key key(EVP_EC_gen("P-256"));
  if (!key) return fail(error, "cannot make the key of " + common_name);
  Cert cert = make_cert(key.get(), common_name, organization, serial, days, issuer.get(), signer.get());
  if (!cert) return fail(error, "cannot make the certificate of " + common_name);
  return save(key_out, pem_key(key.get()), true, error) && save(cert_out, pem_cert(cert.get()), false, error);
}

bool sign_document(const std::string& ca_key, const std::string& ca_cert, const std::string& document, const std::string& out,
                   std::string* error) {
  Key signer = load_key(ca_key, error);
  Cert cert = load_cert(ca_cert, error);
  if (!signer || !cert) return false;
  Bio in(BIO_new_mem_buf(document.data(), static_cast<int>(document.size())));
  P7 p7(PKCS7_sign(cert.get(), signer.get(), nullptr, in.get(), PKCS7_DETACHED | PKCS7_TEXT));
  if (!p7) return fail(error, "cannot sign " + out);
  Bio again(BIO_new_mem_buf(document.data(), static_cast<int>(document.size())));
  Bio smime(BIO_new(BIO_s_mem()));
  if (SMIME_write_PKCS7(smime.get(), p7.get(), again.get(), PKCS7_DETACHED | PKCS7_TEXT) != 1)
    return fail(error, "cannot write the S/MIME of " + out);
  return save(out, bio_text(smime.get()), false, error);
}

bool verify_document(const std::string& ca_cert, const std::string& signed_file, std::string* content, std::string* error) {
  Cert cert = load_cert(ca_cert, error);
  if (!cert) return false;
  Bio file(BIO_new_file(signed_file.c_str(), "r"));
  if (!file) return fail(error, "cannot read " + signed_file);
  BIO* detached = nullptr;
  P7 p7(SMIME_read_PKCS7(file.get(), &detached));
  Bio data(detached);
  if (!p7) return fail(error, signed_file + " is not S/MIME");
  std::unique_ptr<X509_STORE, Free<X509_STORE, X509_STORE_free>> store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), cert.get());
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store.get(), data.get(), out.get(), PKCS7_TEXT) != 1)
    return fail(error, signed_file + " does not verify against " + ca_cert);
  if (content) *content = bio_text(out.get());
  return true;
}

bool write_crl(const std::string& ca_key, const std::string& ca_cert, const std::vector<long>& revoked, int days, const std::string& out,
               std::string* error) {
  Key signer = load_key(ca_key, error);
  Cert issuer = load_cert(ca_cert, error);
  if (!signer || !issuer) return false;
  Crl crl(X509_CRL_new());
  X509_CRL_set_version(crl.get(), 1);
  X509_CRL_set_issuer_name(crl.get(), X509_get_subject_name(issuer.get()));
  std::unique_ptr<ASN1_TIME, Free<ASN1_TIME, ASN1_TIME_free>> now(X509_gmtime_adj(nullptr, 0)),
      next(X509_gmtime_adj(nullptr, static_cast<long>(days) * 86400));
  X509_CRL_set1_lastUpdate(crl.get(), now.get());
  X509_CRL_set1_nextUpdate(crl.get(), next.get());
  for (long serial : revoked) {
    X509_REVOKED* r = X509_REVOKED_new();
    std::unique_ptr<ASN1_INTEGER, Free<ASN1_INTEGER, ASN1_INTEGER_free>> s(ASN1_INTEGER_new());
    ASN1_INTEGER_set(s.get(), serial);
    X509_REVOKED_set_serialNumber(r, s.get());
    X509_REVOKED_set_revocationDate(r, now.get());
    X509_CRL_add0_revoked(crl.get(), r);
  }
  X509_CRL_sort(crl.get());
  if (X509_CRL_sign(crl.get(), signer.get(), EVP_sha256()) <= 0) return fail(error, "cannot sign the revocation list " + out);
  Bio b(BIO_new(BIO_s_mem()));
  PEM_write_bio_X509_CRL(b.get(), crl.get());
  return save(out, bio_text(b.get()), false, error);
}

std::string subject_hash_hex(const std::string& common_name, const std::string& organization) {
  std::unique_ptr<X509_NAME, Free<X509_NAME, X509_NAME_free>> name(X509_NAME_new());
  X509_NAME_add_entry_by_txt(name.get(), "CN", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(common_name.c_str()), -1, -1, 0);
  X509_NAME_add_entry_by_txt(name.get(), "O", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(organization.c_str()), -1, -1, 0);
  unsigned char* der = nullptr;
  const int len = i2d_X509_NAME(name.get(), &der);
  unsigned char hash[SHA256_DIGEST_LENGTH];
  SHA256(der, static_cast<std::size_t>(len > 0 ? len : 0), hash);
  OPENSSL_free(der);
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (int i = 0; i < 6; ++i) out += hex[hash[i] >> 4], out += hex[hash[i] & 15];
  return out;
}

std::string first_in_handshake(const std::string& base, const std::string& organization) {
  for (long n = 0;; ++n) {
    const std::string cn = base + "-" + std::to_string(n);
    if (subject_hash_hex(cn, organization).compare(0, 4, "0000") == 0) return cn;
  }
}

bool read_certificate(const std::string& cert_path, long* serial, std::string* subject, std::string* error) {
  Cert cert = load_cert(cert_path, error);
  if (!cert) return false;
  if (serial) *serial = ASN1_INTEGER_get(X509_get_serialNumber(cert.get()));
  if (subject) {
    X509_NAME* n = X509_get_subject_name(cert.get());
    std::string cn, o;
    char buf[256];
    if (X509_NAME_get_text_by_NID(n, NID_commonName, buf, sizeof buf) > 0) cn = buf;
    if (X509_NAME_get_text_by_NID(n, NID_organizationName, buf, sizeof buf) > 0) o = buf;
    *subject = subject_name(cn, o);
  }
  return true;
}

}  // namespace sm::pki
