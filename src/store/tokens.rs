//! API tokens (`--auth tokens`), kept in the catalogue as hashes.
//!
//! A token reads `telar_<id>_<secret>`: `id` names its row (`t1`, `t2`,
//! ..., or `admin` for the one `TELAR_ADMIN_TOKEN` gives), `secret` is 32
//! bytes from the operating system's generator, in hex. The catalogue
//! keeps the id, a name, whether it is an admin token, its quotas, and the
//! SHA-256 of the secret (with the id, under a fixed label); never the
//! token. A presented token is hashed the same way and compared with the
//! stored hash in constant time (`subtle`). A slow password hash (argon2)
//! is not needed: the secret is 256 random bits, not a password a person
//! chose, so no dictionary can be tried against the hash; and a fast hash
//! keeps every request cheap.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use subtle::ConstantTimeEq;

use super::sql::{Cell, Param};
use super::{Store, StoreError};

const PREFIX: &str = "telar_";
/// The id of the token `TELAR_ADMIN_TOKEN` gives.
pub const ADMIN_ID: &str = "admin";
/// The shortest secret taken (for `TELAR_ADMIN_TOKEN`; made ones have 64).
pub const MIN_SECRET: usize = 32;

/// What one token may use at once, besides the server's own limits
/// (none: only those).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Quotas {
    /// Live sessions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_sessions: Option<u64>,
    /// Particles over its live sessions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_particles: Option<u64>,
    /// Studies running.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_studies: Option<u64>,
    /// Bytes of files its runs keep on this replica's disk.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_stored_bytes: Option<u64>,
}

/// A token as the catalogue holds it (no secret, no hash).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TokenRecord {
    pub id: String,
    pub name: String,
    pub admin: bool,
    pub quotas: Quotas,
    /// RFC 3339.
    pub created: String,
    /// When it was revoked (RFC 3339), if it was.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub revoked: Option<String>,
}

/// Who a request comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct Principal {
    /// The token's id: the owner of what it makes (empty without auth).
    pub owner: String,
    /// Sees and manages every run.
    pub admin: bool,
    pub quotas: Quotas,
}

impl Principal {
    /// Everyone, on a server without auth: the owner of all, no quotas.
    pub fn anyone() -> Self {
        Self {
            owner: String::new(),
            admin: true,
            quotas: Quotas::default(),
        }
    }

    /// Whether it may see run `owner`'s things.
    pub fn may_see(&self, owner: &str) -> bool {
        self.admin || self.owner == owner
    }
}

/// `(id, secret)` of a token, if it has the shape of one.
pub fn parse(token: &str) -> Option<(&str, &str)> {
    let rest = token.strip_prefix(PREFIX)?;
    let (id, secret) = rest.split_once('_')?;
    let id_ok = !id.is_empty() && id.len() <= 32 && id.bytes().all(|b| b.is_ascii_alphanumeric());
    let secret_ok = secret.len() >= MIN_SECRET
        && secret.len() <= 256
        && secret
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_');
    (id_ok && secret_ok).then_some((id, secret))
}

fn hash(id: &str, secret: &str) -> String {
    let mut h = Sha256::new();
    h.update(b"telar-token-v1\0");
    h.update(id.as_bytes());
    h.update(b"\0");
    h.update(secret.as_bytes());
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn new_secret() -> Result<String, StoreError> {
    let mut bytes = [0u8; 32];
    getrandom::fill(&mut bytes).map_err(|e| StoreError::backend("getrandom", e))?;
    Ok(bytes.iter().map(|b| format!("{b:02x}")).collect())
}

impl Store {
    /// Make a token; its value (shown once: only its hash is kept) and row.
    pub fn create_token(
        &self,
        name: &str,
        admin: bool,
        quotas: Quotas,
    ) -> Result<(String, TokenRecord), StoreError> {
        let id = format!("t{}", self.allocate("token")?);
        let secret = new_secret()?;
        let record = self.put_token(&id, name, &secret, admin, quotas)?;
        Ok((format!("{PREFIX}{id}_{secret}"), record))
    }

    /// Keep `TELAR_ADMIN_TOKEN`'s value (`telar_admin_<secret>`) as the
    /// admin token, replacing an earlier one; refused if it is not of
    /// that shape (the message never quotes it).
    pub fn put_admin_token(&self, token: &str) -> Result<TokenRecord, String> {
        match parse(token) {
            Some((ADMIN_ID, secret)) => self
                .put_token(
                    ADMIN_ID,
                    "TELAR_ADMIN_TOKEN",
                    secret,
                    true,
                    Quotas::default(),
                )
                .map_err(|e| e.to_string()),
            _ => Err(format!(
                "TELAR_ADMIN_TOKEN must read telar_admin_<secret>, the secret {MIN_SECRET} to 256 \
                 letters, digits, - or _ (for example telar_admin_$(openssl rand -hex 32))"
            )),
        }
    }

    fn put_token(
        &self,
        id: &str,
        name: &str,
        secret: &str,
        admin: bool,
        quotas: Quotas,
    ) -> Result<TokenRecord, StoreError> {
        let record = TokenRecord {
            id: id.to_string(),
            name: name.to_string(),
            admin,
            quotas,
            created: crate::io::timestamp::now(),
            revoked: None,
        };
        self.backend.execute(
            "INSERT INTO tokens (id, name, hash, admin, quotas, created, revoked) \
             VALUES ($1, $2, $3, $4, $5, $6, NULL) \
             ON CONFLICT (id) DO UPDATE SET name = $2, hash = $3, admin = $4, quotas = $5, \
             revoked = NULL",
            &[
                Param::Text(record.id.clone()),
                Param::Text(record.name.clone()),
                Param::Text(hash(id, secret)),
                Param::Int(i64::from(admin)),
                Param::Text(serde_json::to_string(&quotas).unwrap_or_else(|_| "{}".into())),
                Param::Text(record.created.clone()),
            ],
        )?;
        Ok(record)
    }

    /// Every token, oldest first.
    pub fn tokens(&self) -> Result<Vec<TokenRecord>, StoreError> {
        let rows = self.backend.query(
            "SELECT id, name, admin, quotas, created, revoked FROM tokens ORDER BY created, id",
            &[],
        )?;
        rows.iter().map(|r| token_row(r)).collect()
    }

    /// Revoke token `id` (from now on it is refused); false if there is no
    /// such token or it was revoked already.
    pub fn revoke_token(&self, id: &str) -> Result<bool, StoreError> {
        let n = self.backend.execute(
            "UPDATE tokens SET revoked = $2 WHERE id = $1 AND revoked IS NULL",
            &[
                Param::Text(id.to_string()),
                Param::Text(crate::io::timestamp::now()),
            ],
        )?;
        Ok(n > 0)
    }

    /// Who `token` is, if it is a token of this catalogue that is not
    /// revoked.
    pub fn verify_token(&self, token: &str) -> Result<Option<Principal>, StoreError> {
        let Some((id, secret)) = parse(token) else {
            return Ok(None);
        };
        let rows = self.backend.query(
            "SELECT hash, admin, quotas, revoked FROM tokens WHERE id = $1",
            &[Param::Text(id.to_string())],
        )?;
        let Some(row) = rows.first() else {
            return Ok(None);
        };
        let (Some(Cell::Text(stored)), Some(Cell::Int(admin)), Some(Cell::Text(quotas))) =
            (row.first(), row.get(1), row.get(2))
        else {
            return Err(StoreError::Corrupt {
                id: id.to_string(),
                message: "token row".into(),
            });
        };
        let matches: bool = hash(id, secret).as_bytes().ct_eq(stored.as_bytes()).into();
        let revoked = !matches!(row.get(3), Some(Cell::Null) | None);
        if !matches || revoked {
            return Ok(None);
        }
        Ok(Some(Principal {
            owner: id.to_string(),
            admin: *admin != 0,
            quotas: serde_json::from_str(quotas).unwrap_or_default(),
        }))
    }
}

fn token_row(r: &[Cell]) -> Result<TokenRecord, StoreError> {
    let text = |k: usize| match r.get(k) {
        Some(Cell::Text(s)) => Some(s.clone()),
        _ => None,
    };
    let bad = || StoreError::Corrupt {
        id: text(0).unwrap_or_default(),
        message: "token row".into(),
    };
    Ok(TokenRecord {
        id: text(0).ok_or_else(bad)?,
        name: text(1).ok_or_else(bad)?,
        admin: matches!(r.get(2), Some(Cell::Int(n)) if *n != 0),
        quotas: serde_json::from_str(&text(3).ok_or_else(bad)?).unwrap_or_default(),
        created: text(4).ok_or_else(bad)?,
        revoked: text(5),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_parse_by_shape_and_hash_apart() {
        let secret = "a".repeat(64);
        assert_eq!(
            parse(&format!("telar_t12_{secret}")),
            Some(("t12", secret.as_str()))
        );
        for bad in [
            String::new(),
            format!("Bearer telar_t1_{secret}"),
            format!("telar__{secret}"),
            "telar_t1_short".to_string(),
            format!("telar_t-1_{secret}"),
            format!("other_t1_{secret}"),
            format!("telar_t1_{secret} "),
        ] {
            assert_eq!(parse(&bad), None, "{bad:?}");
        }
        assert_ne!(
            hash("t1", &secret),
            hash("t2", &secret),
            "the id is in the hash"
        );
        assert_eq!(hash("t1", &secret).len(), 64);
    }
}
