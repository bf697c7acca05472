//! A self-hosted image-to-3D server (e.g. an open LRM behind a small HTTP wrapper on a GPU box).
//!
//! Request: `POST {url}` with the image, either raw (`Content-Type: image/png`) or as a
//! `multipart/form-data` file field (default `image`). With [`SelfHostedOptions::api_key_env`]
//! set, `Authorization: Bearer <key>` is sent. Response: the mesh file bytes (any content type
//! except HTML/JSON); the format comes from the magic number, else the `Content-Type`
//! (`model/gltf-binary`, `model/obj`, ...), else [`SelfHostedOptions::format`].

use serde::{Deserialize, Serialize};
use serde_json::json;

use crate::backends::params_json;
use crate::error::ClientError;
use crate::http::{
    Auth, Body, Expect, HttpClient, HttpOptions, Multipart, Request, check_base_url,
};
use crate::secret::Secret;
use crate::types::{BackendId, CallInfo, ImageInput, ImageTo3d, MeshFormat, MeshOutput};
use crate::validate::validate_mesh;

/// How the image is sent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum UploadStyle {
    /// The body is the image itself.
    Raw,
    /// A multipart form with the image in file field `field`.
    Multipart {
        /// Form field name.
        field: String,
    },
}

/// Options of [`SelfHostedImageTo3d`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
#[non_exhaustive]
pub struct SelfHostedOptions {
    /// Endpoint URL (required; no default).
    pub url: String,
    /// Label for reports and cache keys (default `self-hosted`).
    pub model: String,
    /// Upload style (default multipart field `image`).
    pub upload: UploadStyle,
    /// Environment variable with a bearer token, if the server wants one.
    pub api_key_env: Option<String>,
    /// Format to assume when neither the bytes nor the content type say (default GLB).
    pub format: MeshFormat,
    /// Timeouts, size cap, retries.
    pub http: HttpOptions,
}

impl Default for SelfHostedOptions {
    fn default() -> Self {
        SelfHostedOptions {
            url: String::new(),
            model: "self-hosted".to_owned(),
            upload: UploadStyle::Multipart {
                field: "image".to_owned(),
            },
            api_key_env: None,
            format: MeshFormat::Glb,
            http: HttpOptions::default(),
        }
    }
}

impl SelfHostedOptions {
    /// Options for the endpoint `url`.
    pub fn for_url(url: impl Into<String>) -> Self {
        SelfHostedOptions {
            url: url.into(),
            ..Self::default()
        }
    }
    /// Sets [`Self::upload`].
    pub fn with_upload(mut self, v: UploadStyle) -> Self {
        self.upload = v;
        self
    }
    /// Sets [`Self::api_key_env`].
    pub fn with_api_key_env(mut self, v: Option<String>) -> Self {
        self.api_key_env = v;
        self
    }
    /// Sets [`Self::http`].
    pub fn with_http(mut self, v: HttpOptions) -> Self {
        self.http = v;
        self
    }
}

/// Client of a self-hosted image-to-3D endpoint.
#[derive(Debug)]
pub struct SelfHostedImageTo3d {
    opts: SelfHostedOptions,
    client: HttpClient,
}

impl SelfHostedImageTo3d {
    /// A client; `key` is sent as a bearer token when given.
    ///
    /// # Errors
    /// [`ClientError::InvalidConfig`] for a bad URL or HTTP option.
    pub fn new(opts: SelfHostedOptions, key: Option<Secret>) -> Result<Self, ClientError> {
        check_base_url("selfhosted", &opts.url)?;
        let client = HttpClient::new("selfhosted", &opts.http, key, opts.api_key_env.as_deref())?;
        Ok(SelfHostedImageTo3d { opts, client })
    }

    /// A client reading the optional token from `opts.api_key_env`.
    ///
    /// # Errors
    /// [`ClientError::MissingApiKey`] when the variable is named but unset; as [`Self::new`].
    pub fn from_env(opts: SelfHostedOptions) -> Result<Self, ClientError> {
        let key = match &opts.api_key_env {
            Some(var) => Some(Secret::from_env(var)?),
            None => None,
        };
        SelfHostedImageTo3d::new(opts, key)
    }
}

impl ImageTo3d for SelfHostedImageTo3d {
    fn id(&self) -> BackendId {
        BackendId {
            backend: "selfhosted".to_owned(),
            model: self.opts.model.clone(),
            params: params_json(json!({ "url": crate::http::display_url(&self.opts.url) })),
        }
    }

    fn image_to_3d(&self, image: ImageInput<'_>) -> Result<MeshOutput, ClientError> {
        let ext = image.extension()?;
        let mut info = CallInfo::new(self.id());
        let body = match &self.opts.upload {
            UploadStyle::Raw => Body {
                content_type: image.mime.to_owned(),
                bytes: image.bytes.to_vec(),
            },
            UploadStyle::Multipart { field } => Multipart::default()
                .file(field, &format!("image.{ext}"), image.mime, image.bytes)
                .finish(),
        };
        let auth = if self.opts.api_key_env.is_some() {
            Auth::Bearer
        } else {
            Auth::None
        };
        let req = Request::post(self.opts.url.clone(), auth, Expect::Binary, body);
        let reply = self.client.execute(&req, &mut info)?;
        let format = MeshFormat::sniff(&reply.body)
            .or_else(|| MeshFormat::from_content_type(&reply.content_type))
            .unwrap_or(self.opts.format);
        validate_mesh(&reply.body, format, "self-hosted mesh")?;
        Ok(MeshOutput {
            bytes: reply.body,
            format,
            info,
        })
    }
}
