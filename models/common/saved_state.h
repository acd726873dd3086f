/*
 * Saved FMU states shared by the FMI 2.0 and 3.0 wrappers: a small header (the wrapper's state
 * machine position and the model's size) followed by a copy of the model's state bytes, so that
 * get/set/serialize/deserialize are plain memcpy.
 */
#ifndef DFID_SAVED_STATE_H
#define DFID_SAVED_STATE_H

#include <stdlib.h>
#include <string.h>

#include "model_api.h"

typedef struct {
    int state;
    size_t size;
} SavedHeader;

static size_t saved_size(void) { return sizeof(SavedHeader) + model_state_size(); }

/* Capture into `existing` (or a new block); NULL when out of memory. */
static void *saved_capture(void *existing, int state, const void *model) {
    SavedHeader *h = (SavedHeader *)(existing ? existing : malloc(saved_size()));
    if (!h) return NULL;
    h->state = state;
    h->size = model_state_size();
    memcpy(h + 1, model, model_state_size());
    return h;
}

/* Restore; 0 on success, -1 when the block is not a state of this model. */
static int saved_apply(const void *blob, int *state, void *model) {
    const SavedHeader *h = (const SavedHeader *)blob;
    if (!h || h->size != model_state_size()) return -1;
    memcpy(model, h + 1, model_state_size());
    *state = h->state;
    return 0;
}

/* A new block from serialized bytes; NULL when the size or content does not fit this model. */
static void *saved_from_bytes(const void *bytes, size_t size) {
    SavedHeader *h;
    if (size != saved_size()) return NULL;
    h = (SavedHeader *)malloc(saved_size());
    if (!h) return NULL;
    memcpy(h, bytes, saved_size());
    if (h->size != model_state_size()) {
        free(h);
        return NULL;
    }
    return h;
}

#endif
